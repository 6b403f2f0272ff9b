"""The ground: terrains as height functions with their derivatives (plane, sinusoid, maps)."""
