"""FAC on a grid: the polytope ``G u <= h`` of one state and the grid controls inside it.

Pure geometry over ``(G, h, grid)``, independent of robots and terrains:

- :mod:`~mm_fac.fac.constraints` ``Constraints``: ``G``, ``h`` and the name of every row;
- :mod:`~mm_fac.fac.grid` the acceleration grid, the counters' budget, the reference check;
- :mod:`~mm_fac.fac.counting` the exact counts (fast and brute force) and even sampling;
- :mod:`~mm_fac.fac.kernels` the fast counter's numba kernels;
- :mod:`~mm_fac.fac.box` the certified bounding box of the feasible points;
- :mod:`~mm_fac.fac.estimate` a sampled count with a confidence interval beyond the budget.
"""

from mm_fac.fac.box import count_upper_bound, feasible_box
from mm_fac.fac.constraints import Constraints
from mm_fac.fac.counting import (
    REJECTION_DRAWS,
    count,
    count_brute,
    count_fast,
    feasible_mask_2d,
    sample_feasible,
)
from mm_fac.fac.estimate import FacEstimate, estimate_count
from mm_fac.fac.grid import (
    COUNT_LIMITS,
    AccelerationGrid,
    check_count_budget,
    check_problem,
    count_work,
    feasible_points,
)

__all__ = [
    "COUNT_LIMITS",
    "REJECTION_DRAWS",
    "AccelerationGrid",
    "Constraints",
    "FacEstimate",
    "check_count_budget",
    "check_problem",
    "count",
    "count_brute",
    "count_fast",
    "count_upper_bound",
    "count_work",
    "estimate_count",
    "feasible_box",
    "feasible_mask_2d",
    "feasible_points",
    "sample_feasible",
]
