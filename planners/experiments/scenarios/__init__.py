"""Shipped scenarios (TOML): terrain, robot, start, goal and planner settings."""
