"""Scenario files (TOML) shipped with mm_fac: terrain, robot, start, goal, planner settings."""
