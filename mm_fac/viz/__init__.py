"""Figures and the meshcat viewer (edge of the library: imports the core, never the reverse)."""
