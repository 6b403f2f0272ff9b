"""Unknown (NaN) cells of a map and the search: a goal walled off by them is proved so before
any expansion (planners.algorithms.walls), and a goal on them is refused."""

from __future__ import annotations

import numpy as np
import pytest

import mm_fac
import planners


def _ring_map(gap: bool = False) -> mm_fac.ElevationMap:
    """Flat 10 m x 8 m at 0.1 m; unknown cells 1.5-1.8 m round (7, 4), open east with ``gap``."""
    xs, ys = np.arange(101) * 0.1, np.arange(81) * 0.1
    gx, gy = np.meshgrid(xs, ys)
    r = np.hypot(gx - 7.0, gy - 4.0)
    ring = (r >= 1.5) & (r <= 1.8)
    if gap:
        ring &= ~((gx > 7.0) & (np.abs(gy - 4.0) < 1.2))
    return mm_fac.ElevationMap(np.where(ring, np.nan, 0.0), 0.1, (0.0, 0.0))


def test_a_goal_walled_off_by_unknown_cells_ends_the_search_before_any_expansion():
    from planners.algorithms.walls import walled_off

    robot = mm_fac.load_robot("paper", with_arm=False, visuals=False)
    start = mm_fac.State(2.0, 4.0, 0.0)
    config = planners.PlannerConfig(max_expansions=300, time_limit=600.0)
    path = planners.plan(robot, _ring_map(), start, (7.0, 4.0), config)
    assert path.status == "exhausted" and path.metadata["stopped_by"] == "walled_off"
    assert path.metadata["search"]["expansions"] == 0 and path.n_steps == 0
    assert "walled off by unknown ground" in path.metadata["message"]
    ring_cells = int((~_ring_map().known).sum())
    assert path.metadata["walled_off_unknown_cells"] == ring_cells  # the whole ring, no more
    # a gap wider than the robot in the ring: not walled off (the search may try)
    assert walled_off(robot, _ring_map(gap=True), start, (7.0, 4.0), 0.25) is None
    # and a goal outside the ring, the start inside it: walled off the other way round
    inside = mm_fac.State(7.0, 4.0, 0.0)
    assert walled_off(robot, _ring_map(), inside, (2.0, 4.0), 0.25) is not None


def test_a_goal_on_unknown_ground_is_a_clear_error():
    from mm_fac.errors import InputError

    robot = mm_fac.load_robot("paper", with_arm=False, visuals=False)
    config = planners.PlannerConfig(max_expansions=5, time_limit=600.0)
    with pytest.raises(InputError, match=r"the goal \(8\.6, 4\) m stands on unknown ground"):
        planners.plan(robot, _ring_map(), mm_fac.State(2.0, 4.0, 0.0), (8.6, 4.0), config)
