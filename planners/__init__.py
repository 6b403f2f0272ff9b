"""Planners on top of mm_fac: the incremental FAC planner, its metrics, scenarios."""
