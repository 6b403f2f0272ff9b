"""Studies: many plans (terrains x pairs x arms x models x planners), resumable, on Ray."""
