"""The per-state problem: the stable controls ``G u <= h`` of one state, counted and normalised."""
