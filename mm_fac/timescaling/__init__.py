"""Time-optimal re-timing of a planned path under the stability constraints (paper ref. [21]).

A planner fixes the speeds step by step. This package keeps its path and finds the
fastest timing of it that keeps every wheel in contact and within its friction limit (eq. 33),
the arm following its planned joint path.

- :mod:`~mm_fac.timescaling.path`: splines in the path parameter ``s`` (:class:`PathSpline`)
  and their samples (:class:`PathSamples`).
- :mod:`~mm_fac.timescaling.problem`: the constraint form ``a(s) sdd + b(s) sd^2 + c(s) <= 0``
  (:func:`constraint_coefficients`, :class:`Limits`, :class:`TimeScalingProblem`).
- :mod:`~mm_fac.timescaling.solvers`: CasADi + IPOPT (:func:`solve_casadi`) and the TOPP-RA
  cross-check (:func:`solve_toppra`).
- :mod:`~mm_fac.timescaling.retiming`: re-timing a trajectory end to end (:func:`retime`).
"""

from mm_fac.timescaling.path import (
    PARAMETERS,
    PathSamples,
    PathSpline,
    path_from_trajectory,
)
from mm_fac.timescaling.problem import (
    Limits,
    TimeScalingProblem,
    constraint_coefficients,
)
from mm_fac.timescaling.retiming import (
    BOUNDARY,
    RetimeResult,
    planned_path_speed,
    retime,
)
from mm_fac.timescaling.solvers import (
    X_MAX,
    TimeScalingSolution,
    max_velocity_curve,
    solve_casadi,
    solve_toppra,
    traversal_times,
)

__all__ = [
    "BOUNDARY",
    "PARAMETERS",
    "X_MAX",
    "Limits",
    "PathSamples",
    "PathSpline",
    "RetimeResult",
    "TimeScalingProblem",
    "TimeScalingSolution",
    "constraint_coefficients",
    "max_velocity_curve",
    "path_from_trajectory",
    "planned_path_speed",
    "retime",
    "solve_casadi",
    "solve_toppra",
    "traversal_times",
]
