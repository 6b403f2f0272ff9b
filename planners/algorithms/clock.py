"""When a plan's ``time_limit`` starts: at the plan's entry, numba's one-off compilation aside.

Every planner (:mod:`planners.algorithms.search`, :mod:`~planners.algorithms.greedy`,
:mod:`~planners.algorithms.ompl_peer`) counts its ``time_limit`` [s] from its entry, before
the checks, the guide, the walls' test and the evaluator, so that the whole plan is within
it. The one exception is numba's kernels, the exact counter's (:mod:`mm_fac.fac.kernels`) and
an elevation map's jet (:mod:`mm_fac.world.bspline`): the first use in a process compiles them
(the first plan of a fresh install, tens of seconds) or loads them from their disk cache (a
few seconds); :func:`plan_clock` has that done first, once per process, so that no plan's
budget pays for it.
"""

from __future__ import annotations

import functools
import time

import numpy as np

__all__ = ["plan_clock"]


@functools.cache
def _kernels_ready() -> None:
    from mm_fac.fac import AccelerationGrid, count_fast
    from mm_fac.world.bspline import spline_jet

    count_fast(np.zeros((1, 2)), np.ones(1), AccelerationGrid.with_arm(points=2, n_arm=0))
    knots = np.r_[np.zeros(6), np.ones(6)]  # one quintic span: an elevation map's jet kernel
    spline_jet(knots, knots, np.zeros((6, 6)), 5, np.zeros(1), np.zeros(1))


def plan_clock() -> float:
    """``time.perf_counter()`` [s] a plan's budget counts from: now, the kernels loaded."""
    _kernels_ready()
    return time.perf_counter()
