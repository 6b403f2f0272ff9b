"""Forces: the required wrench (Newton-Euler, RNEA), contact models, wrench cone, tip-over."""
