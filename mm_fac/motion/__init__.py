"""Motion on the ground: state, posture (eq. 3, 8-15), base kinematics, the evolution model."""
