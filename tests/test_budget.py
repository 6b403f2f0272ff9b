"""Budgets instead of hangs: exact counts refuse oversized grids at once, normal use fits."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mm_fac import fac
from mm_fac.errors import GridTooLargeError, InputError
from mm_fac.fac import AccelerationGrid, count, count_brute, count_fast, sample_feasible
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import default_grid, flat_ground_fac

Z1_FREE = AccelerationGrid.with_arm(points=100, n_arm=6)  # a free 6-joint arm: 100**8 points
ONE_ROW = (np.array([[1.0] + [0.0] * 7]), np.array([0.0]))


def test_cost_model():
    assert fac.count_work((100, 100, 100, 100), "fast") == 100**3 + 4 * 100
    assert fac.count_work((100, 100), "fast") == 100 + 2 * 100
    assert fac.count_work((7,), "fast") == 1 + 7
    assert fac.count_work((100, 100, 100, 100), "brute") == 100**4
    with pytest.raises(InputError, match="method"):
        fac.count_work((3, 3), "magic")


def test_planner_grids_are_within_budget():
    """The planners' grids (100**2 base, 100**4 free 2-joint arm) and bench's brute 100**4."""
    for points in ((100, 100), (100,) * 4):
        fac.check_count_budget(points, "fast")
        fac.check_count_budget(points, "brute")


@pytest.mark.parametrize("counter", [count_fast, count_brute, count])
def test_oversized_grid_raises_before_counting(counter):
    with pytest.raises(GridTooLargeError) as caught:
        counter(*ONE_ROW, Z1_FREE)
    error = caught.value
    assert isinstance(error, InputError)
    assert error.points == (100,) * 8 and error.size == 100**8
    assert error.work > error.limit and error.method in ("fast", "brute")
    message = str(error)
    assert "100 points per axis in 8 dimensions = 1e16 points" in message
    assert "\n" not in message


def test_sampling_beyond_the_budget_draws_feasible_grid_points():
    """Beyond the exact counter's budget sample_feasible draws (rejection) instead of raising."""
    G, h = ONE_ROW  # u0 <= 0: half the grid  # noqa: N806
    drawn = sample_feasible(G, h, Z1_FREE, 10, seed=3)
    assert drawn.shape == (10, 8) and np.all(drawn[:, 0] <= 0)
    axes = Z1_FREE.axes
    assert all(np.isin(drawn[:, j], axes[j]).all() for j in range(8))  # on the grid
    assert len({tuple(r) for r in drawn}) == 10
    np.testing.assert_array_equal(drawn, sample_feasible(G, h, Z1_FREE, 10, seed=3))
    assert sample_feasible(G, h - 1e9, Z1_FREE, 10).shape == (0, 8)  # none feasible


def test_message_of_a_mixed_grid_and_a_hint():
    error = GridTooLargeError((5, 10**9), 10**9 + 5, 10**8, "fast", hint="try fewer")
    assert str(error) == ("grid too large for the fast count: 5x1000000000 points in 2 "
                          "dimensions = 5e9 points (1e9 columns to scan, limit 1e8); try fewer")


def test_limits_can_be_raised(monkeypatch):
    grid = AccelerationGrid.with_arm(points=8, n_arm=2)
    monkeypatch.setitem(fac.COUNT_LIMITS, "brute", 100)
    with pytest.raises(GridTooLargeError, match="brute count"):
        count_brute(np.zeros((1, 4)), np.ones(1), grid)
    monkeypatch.setitem(fac.COUNT_LIMITS, "brute", 8**4)
    assert count_brute(np.zeros((1, 4)), np.ones(1), grid) == 8**4


def test_fast_path_still_counts_100_pow_4():
    """vdot <= 0 on the default 4D grid: 50 of the 100 vdot values, times 100**3."""
    G = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, -1.0]])  # noqa: N806
    grid = AccelerationGrid.with_arm()
    assert grid.size == 100**4
    assert count_fast(G, np.array([0.0, 20.0]), grid) == 50 * 100**3


def test_flat_ground_normaliser_beyond_the_budget_is_estimated():
    """A 100000^4 grid cannot be counted: its normaliser is estimated, and the feasible share
    of so fine a grid is the 100^4 grid's to the estimate's half-width (0.002) and the 100^4
    grid's own discretisation (about 0.01)."""
    robot = load_robot("paper")
    huge = default_grid(robot, points=100_000)
    share = flat_ground_fac(robot, huge) / huge.size
    exact = flat_ground_fac(robot, default_grid(robot)) / 100**4
    assert exact > 0 and abs(share - exact) < 0.015


def test_fac_is_exact_or_refused_and_fac_or_estimate_says_it_estimates(monkeypatch):
    """Beyond the budget ``fac()`` refuses (naming the estimate), ``fac_or_estimate()`` gives
    the estimate's rounded count; within it both are the exact count."""
    from mm_fac.motion.state import State
    from mm_fac.stability.map import fac_is_exact, stability_map
    from mm_fac.world.terrain import Sinusoid

    robot = load_robot("paper")
    grid = default_grid(robot, points=30)
    state = State(1.0, -2.0, 0.4, 0.6, 0.2, arm_angles=[0.3, -0.6], arm_rates=[0.0, 0.0])
    smap = stability_map(robot, Sinusoid(0.3, 0.5, 0.3, 0.5), state)
    exact = smap.fac(grid)
    assert exact > 0 and smap.fac_or_estimate(grid) == exact
    again = stability_map(robot, Sinusoid(0.3, 0.5, 0.3, 0.5), state)
    monkeypatch.setitem(fac.COUNT_LIMITS, "fast", 10)
    assert not fac_is_exact(grid)
    with pytest.raises(GridTooLargeError, match=r"fac_estimate\(\)"):
        again.fac(grid)
    estimated = again.fac_or_estimate(grid, half_width=0.01)
    assert estimated == round(again.fac_estimate(grid, half_width=0.01).count)
    assert estimated != exact and abs(estimated - exact) <= 0.01 * grid.size
    assert smap.fac(grid) == exact  # counted before: remembered, not recounted


# ---- the planners' time budget at any distance (issue 24) ----------------------------------

FAR = 1e9
"""A goal 1e9 m away: the guide, the walls' check and the search must not scale with it."""

SLACK = 2.0
"""Seconds a plan may end past its ``time_limit``: the last expansion's overrun and the
recording of the partial path (generous: a loaded machine)."""


def _slope():
    from mm_fac.world.spec import parse_terrain

    return parse_terrain("plane:slope_deg=5,dir_deg=0")


def test_a_plan_to_a_goal_1e9_m_away_ends_within_its_budget(base_robot):
    import time

    import planners
    from mm_fac.motion.state import State
    from mm_fac.stability.map import stability_map
    from planners import PlannerConfig

    terrain, start = _slope(), State(0.0, 0.0, 0.0)
    stability_map(base_robot, terrain, start, "cwc")  # compiled (and cached) before the clock
    config = PlannerConfig(time_limit=1.0)
    # the guide's slope table too (once per robot and model in a process)
    planners.plan(base_robot, terrain, start, (FAR, 0.0), replace(config, max_expansions=1))
    began = time.perf_counter()
    trajectory = planners.plan(base_robot, terrain, start, (FAR, 0.0), config)
    elapsed = time.perf_counter() - began
    assert elapsed < config.time_limit + SLACK, elapsed
    assert trajectory.status == "timeout"
    assert trajectory.metadata["stopped_by"] == "time_limit"
    assert trajectory.n_steps >= 1 and trajectory.x[-1] > trajectory.x[0]  # towards the goal
    assert abs(trajectory.y[-1]) < trajectory.x[-1]
    assert trajectory.metadata["guide_cells"] < 2000  # the window's, not the corridor's


def test_the_guide_is_bounded_by_its_window_not_the_distance(base_robot):
    from mm_fac.motion.state import State
    from planners import PlannerConfig
    from planners.algorithms.cost_to_go import CostToGo

    terrain, start = _slope(), State(0.0, 0.0, 0.0)
    config = PlannerConfig(guide_radius=3.0, time_limit=600.0)  # no clock within the test
    tested = {}
    for distance in (100.0, FAR):
        guide = CostToGo(base_robot, terrain, start, (distance, 0.0), config)
        assert guide.windowed
        seconds = guide(0.0, 0.0)
        assert seconds == pytest.approx(distance / config.top_speed, rel=1e-3)
        assert guide.stopped_by is None
        tested[distance] = guide.tested
    assert 0 < tested[FAR] <= 1.5 * tested[100.0], tested
    assert tested[FAR] <= 20 * 3.0 / config.guide_cell  # about 7 per cell, start to edge


def test_the_guide_goes_round_a_ridge_within_its_window(base_robot):
    """The goal 5 m away beyond a 4 m window: the ridge inside the window is still gone round."""
    from mm_fac.motion.state import State
    from mm_fac.world.elevation_map import ElevationMap
    from planners import PlannerConfig
    from planners.algorithms.cost_to_go import CostToGo

    axis = np.arange(-4, 4.01, 0.1)  # test_search's ridge: 1 m along x = 0 for y < 0.5
    x, y = np.meshgrid(axis, axis)
    ridge = ElevationMap(np.exp(-(x / 0.35) ** 2) / (1.0 + np.exp((y - 0.5) / 0.15)),
                         spacing=0.1, origin=(-4, -4))
    config = PlannerConfig(contact="lateral", guide_radius=4.0, time_limit=600.0)
    guide = CostToGo(base_robot, ridge, State(-2.5, -1.5, 0.0), (2.5, -1.5), config)
    assert guide.windowed
    across = guide(-2.5, -1.5)
    assert across > 5.0 / config.v_max * 1.2  # longer than straight across: round the ridge
    assert guide(0.0, -3.0) > across / 2  # on the ridge: far round it, or no way at all


def test_the_guide_falls_back_to_the_straight_line_past_the_deadline(base_robot):
    import time

    from mm_fac.motion.state import State
    from planners import PlannerConfig
    from planners.algorithms.cost_to_go import CostToGo

    config = PlannerConfig()
    guide = CostToGo(base_robot, _slope(), State(0.0, 0.0, 0.0), (FAR, 0.0), config,
                     deadline=time.perf_counter())
    assert guide(1.0, 0.0) == pytest.approx((FAR - 1.0) / config.top_speed)
    assert guide.tested == 0 and guide.stopped_by == "deadline"


def test_greedy_stops_at_its_time_limit(base_robot):
    import planners
    from mm_fac.motion.state import State
    from planners import PlannerConfig

    config = PlannerConfig(planner="greedy", time_limit=1e-3)
    trajectory = planners.plan(base_robot, _slope(), State(0.0, 0.0, 0.0), (FAR, 0.0), config)
    assert trajectory.status == "timeout"
    assert "time limit" in trajectory.metadata["message"]
    assert trajectory.n_steps <= 1
