"""Matplotlib figures and tables of trajectories and re-timings (the paper's figures)."""
