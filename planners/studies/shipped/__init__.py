"""Shipped study definitions (TOML): planners x contact models x arms on seeded pairs."""
