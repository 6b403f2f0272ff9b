"""The robot: URDF -> Pinocchio, the chassis and its wheel contacts, the arm, locked arms."""
