"""The search planner: around a ridge, out of nowhere, stability of every state, statuses."""

import math
from dataclasses import replace

import numpy as np
import pytest

import planners
from mm_fac.errors import InputError
from mm_fac.motion import evolution
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.stability.map import stability_map
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Plane, Sinusoid
from planners import PlannerConfig
from planners.algorithms.config import limit_rows
from planners.algorithms.cost_to_go import CostToGo
from planners.algorithms.search import (
    lattice_cell,
    predicted_state,
    step_cost,
    time_to_go,
)

LATERAL = ContactModel("lateral")


def ridge_map() -> ElevationMap:
    """A 1 m ridge along x = 0 for y < 0.5 (slopes far beyond what the base can stand on),
    open ground beyond it; 8 m x 8 m."""
    axis = np.arange(-4, 4.01, 0.1)
    x, y = np.meshgrid(axis, axis)
    wall = np.exp(-(x / 0.35) ** 2) / (1.0 + np.exp((y - 0.5) / 0.15))
    return ElevationMap(wall, spacing=0.1, origin=(-4, -4))


def pit_map(floor: float = 1.0) -> ElevationMap:
    """A square pit: flat floor of half-width ``floor`` [m], walls 1 m high; 6 m x 6 m."""
    axis = np.arange(-3, 3.01, 0.1)
    x, y = np.meshgrid(axis, axis)
    radius = np.maximum(np.abs(x), np.abs(y))
    return ElevationMap(1.0 / (1.0 + np.exp(-(radius - floor) / 0.08)), spacing=0.1,
                        origin=(-3, -3))


def assert_stable_path(robot, terrain, trajectory, config):
    """Every state has FAC > 0, its applied control is stable and keeps the limits."""
    assert trajectory.n_states >= 2
    for k in range(trajectory.n_states):
        state = trajectory.state(k)
        smap = stability_map(robot, terrain, state, config.contact)
        assert smap.fac(trajectory.info.grid) > 0, k
        u = trajectory.controls[k]
        assert smap.forces.feasible(u), k
        if k < trajectory.n_states - 1:
            assert limit_rows(robot, state, config).feasible(u), k
    assert trajectory.normalized_fac.min() >= config.min_fac


@pytest.fixture(scope="module")
def ridge_runs(base_robot):
    terrain, start, goal = ridge_map(), State(-2.5, -1.5, 0.0), (2.5, -1.5)
    config = PlannerConfig(contact=LATERAL, first_solution=True, time_limit=600)  # a safety net
    return terrain, config, {name: planners.plan(base_robot, terrain, start, goal,
                                                 replace(config, planner=name))
                             for name in ("greedy", "search")}


def test_the_search_goes_round_a_ridge_the_greedy_planner_walks_into(base_robot, ridge_runs):
    terrain, config, runs = ridge_runs
    greedy, found = runs["greedy"], runs["search"]
    assert greedy.status == "no_feasible_control"
    assert greedy.x[-1] < -0.5  # stuck in front of the ridge
    assert found.status == "reached" and found.metadata["stopped_by"] == "first_solution"
    assert found.metadata["planner"] == "search"
    assert math.hypot(found.x[-1] - 2.5, found.y[-1] + 1.5) <= config.goal_radius
    assert found.y.max() > 0.5  # round the end of the ridge, not over it
    assert_stable_path(base_robot, terrain, found, config)


def test_the_path_is_the_evolution_model(base_robot, ridge_runs):
    from mm_fac.motion import evolution

    terrain, config, runs = ridge_runs
    found = runs["search"]
    for k in range(found.n_steps):
        after = evolution.integrate(terrain, base_robot.wheels, found.state(k),
                                    found.controls[k][None], config.dt)[0]
        assert (after.x, after.y, after.heading, after.v) == pytest.approx(
            (found.x[k + 1], found.y[k + 1], found.heading[k + 1], found.v[k + 1]), abs=1e-9)


def test_a_walled_in_start_ends_exhausted(base_robot):
    config = PlannerConfig(contact=LATERAL, v_max=0.5, candidates=8, cell_size=0.5,
                           heading_cell=math.pi / 4, speed_cell=0.5, rate_cell=1.0,
                           grid_points=40, time_limit=600)  # ends exhausted, not by the clock
    trajectory = planners.plan(base_robot, pit_map(), State(0.0, 0.0, 0.0), (2.5, 2.5), config)
    meta = trajectory.metadata
    assert trajectory.status == "exhausted" and meta["stopped_by"] == "exhausted"
    assert meta["search"]["dropped_unstable"] > 0  # the walls, not the map's edge
    assert meta["search"]["left_map"] == 0
    assert np.abs(trajectory.x).max() < 1.0 and np.abs(trajectory.y).max() < 1.0


def test_same_seed_same_path_and_the_seed_matters(base_robot):
    terrain = Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    config = PlannerConfig(max_expansions=8, seed=4, time_limit=600)
    start, goal = State(-2.0, -1.0, 0.3), (1.5, 1.0)
    first = planners.plan(base_robot, terrain, start, goal, config)
    again = planners.plan(base_robot, terrain, start, goal, config)
    other = planners.plan(base_robot, terrain, start, goal, replace(config, seed=5))
    assert first.metadata["stopped_by"] in ("max_expansions", "exhausted")
    np.testing.assert_array_equal(first.controls, again.controls)
    np.testing.assert_array_equal(first.x, again.x)
    assert first.metadata["search"] == again.metadata["search"]
    assert not (first.n_states == other.n_states
                and np.array_equal(first.controls, other.controls))


def test_anytime_on_the_cost_improves_on_its_first_path(base_robot):
    terrain = Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    start, goal = State(-2.0, -1.0, 0.3), (1.5, 1.0)
    quick = planners.plan(base_robot, terrain, start, goal,
                          PlannerConfig(first_solution=True, time_limit=600))
    longer = planners.plan(base_robot, terrain, start, goal,  # 4 more paths within 5 expansions
                           PlannerConfig(max_expansions=quick.metadata["search"]["expansions"]
                                         + 10, time_limit=600, floor_step=0.0))
    assert quick.status == longer.status == "reached"
    costs = [s["cost"] for s in longer.metadata["solutions"]]
    first = [s["cost"] for s in quick.metadata["solutions"]]  # found in one expansion
    assert costs[:len(first)] == pytest.approx(first)
    assert quick.metadata["cost"] == pytest.approx(first[-1])
    assert all(b < a for a, b in zip(costs, costs[1:], strict=False))
    assert longer.metadata["cost"] == pytest.approx(costs[-1])
    assert longer.metadata["cost"] <= quick.metadata["cost"]
    # the recorded cost is the path's: the sum of its steps' costs
    config = PlannerConfig()
    total = sum(config.dt * (1 + config.stability_weight * (1 / min(1.0, max(f, 0.01)) - 1))
                for f in longer.normalized_fac[1:])
    assert longer.metadata["cost"] == pytest.approx(total)


def test_min_fac_holds_along_the_path(base_robot):
    terrain = Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    start, goal = State(-2.0, -1.0, 0.3), (1.5, -3.0)
    at_start = stability_map(base_robot, terrain, start, "paper").normalized_fac()  # 0.753
    config = PlannerConfig(first_solution=True, contact=ContactModel("paper"), time_limit=600)
    free = planners.plan(base_robot, terrain, start, goal, config)
    assert free.status == "reached" and free.normalized_fac.min() < 0.74  # 0.727
    bounded = replace(config, min_fac=0.74)
    trajectory = planners.plan(base_robot, terrain, start, goal, bounded)
    assert trajectory.status == "reached"
    assert_stable_path(base_robot, terrain, trajectory, bounded)
    too_much = planners.plan(base_robot, terrain, start, goal,
                             replace(config, min_fac=at_start + 0.01))
    assert too_much.status == "start_unstable" and too_much.n_states == 1


def test_an_unstable_start_is_reported(base_robot):
    steep = Plane(np.radians(60.0), 0.0)  # FAC 0 facing up the slope, 424 across it
    trajectory = planners.plan(base_robot, steep, State(0, 0, 0), (3, 0), PlannerConfig())
    assert trajectory.status == "start_unstable" and trajectory.n_states == 1
    assert "FAC 0" in trajectory.metadata["message"]


def test_timeout_keeps_the_partial_path_closest_to_the_goal(base_robot):
    config = PlannerConfig(max_expansions=6, time_limit=600.0)  # the budget binds, not the clock
    trajectory = planners.plan(base_robot, Plane(0.0), State(0, 0, 0), (8, 0), config)
    assert trajectory.status == "timeout"
    assert trajectory.metadata["stopped_by"] == "max_expansions"
    assert trajectory.n_states > 1 and trajectory.x[-1] > trajectory.x[0]


def test_predicted_state_is_the_evolution_on_flat_ground(base_robot):
    """Straight: exactly the evolution model's state; turning 0.4 rad: within 1 cm after 0.4 s."""
    start = State(1.0, -2.0, 0.7, 0.6, 0.3)
    for control, tolerance in (([0.8, 0.0], 1e-9), ([-1.5, 0.0], 1e-9), ([0.5, 2.0], 1e-2)):
        u = np.array(control)
        straight = start.replace(heading_rate=0.0) if tolerance < 1e-6 else start
        stepped = evolution.integrate(Plane(0.0), base_robot.wheels, straight, u[None], 0.2)[0]
        stepped = evolution.integrate(Plane(0.0), base_robot.wheels, stepped, u[None], 0.2)[0]
        guess = predicted_state(straight, u, 0.4)
        assert math.hypot(guess.x - stepped.x, guess.y - stepped.y) < tolerance
        assert guess.heading == pytest.approx(stepped.heading, abs=1e-12)
        assert guess.v == pytest.approx(stepped.v) and guess.heading_rate == pytest.approx(
            stepped.heading_rate)


def test_lazy_and_eager_children_both_give_stable_paths_lazy_measuring_fewer(base_robot, waves):
    """The same problem with children measured lazily and eagerly: both reach the goal on a
    path whose every state is stable under its control; lazy measures a fraction."""
    start, goal = State(-2.0, -1.0, 0.3), (1.5, 1.0)
    runs = {}
    for lazy in (True, False):
        config = PlannerConfig(first_solution=True, lazy=lazy, time_limit=600,
                               contact=ContactModel("lateral"), guide_cell=0)
        runs[lazy] = planners.plan(base_robot, waves, start, goal, config)
    for trajectory in runs.values():
        assert trajectory.status == "reached"
        assert trajectory.fac.min() > 0
        for k in range(len(trajectory.x) - 1):
            smap = stability_map(base_robot, waves, trajectory.state(k), "lateral")
            assert smap.constraints.feasible(trajectory.controls[k])
    measured = {lazy: runs[lazy].metadata["search"]["evaluated"] for lazy in runs}
    assert measured[True] < measured[False] / 3


def test_ctrl_c_returns_the_best_path_so_far(base_robot):
    seen = []

    def progress(expansions, distance, fac):
        seen.append((expansions, distance, fac))
        if expansions == 4:
            raise KeyboardInterrupt

    trajectory = planners.plan(base_robot, Plane(0.0), State(0, 0, 0), (8, 0),
                               PlannerConfig(time_limit=600.0), progress=progress)
    assert trajectory.status == "interrupted"
    assert trajectory.metadata["stopped_by"] == "interrupted"
    assert [s[0] for s in seen] == [1, 2, 3, 4]
    distances = [s[1] for s in seen]  # the best distance to the goal: never worse, and better
    assert all(b <= a for a, b in zip(distances, distances[1:], strict=False))
    assert distances[-1] < 8
    end = math.hypot(8 - trajectory.x[-1], trajectory.y[-1])
    assert end == pytest.approx(seen[-1][1], abs=1e-9)


def test_anytime_raises_the_floor_of_its_first_path(base_robot):
    """The default anytime phase: each path found has a higher least normalised FAC than the
    one before, every state keeps it, and none exceeds the start's."""
    terrain = Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    start, goal = State(2.96, -2.69, -1.89), (-4.48, -0.95)  # pair 5 of the default study (seed 0)
    # 90 expansions: the first path (23) and two raised floors; a budget, not the clock
    config = PlannerConfig(max_expansions=90, time_limit=600, contact=ContactModel("cwc"))
    quick = planners.plan(base_robot, terrain, start, goal, replace(config, first_solution=True))
    raised = planners.plan(base_robot, terrain, start, goal, config)
    floors = raised.metadata["floors"]
    assert raised.status == "reached" and len(floors) >= 2
    assert floors[0] == pytest.approx(quick.normalized_fac.min())
    assert all(b > a for a, b in zip(floors, floors[1:], strict=False))
    assert raised.normalized_fac.min() == pytest.approx(floors[-1])
    assert floors[-1] <= raised.normalized_fac[0]
    assert_stable_path(base_robot, terrain, raised, replace(config, min_fac=floors[-1] - 1e-9))


def test_the_floors_may_rise_above_the_flat_grounds_fac():
    """A start with more feasible accelerations than at rest on flat ground (normalised FAC
    above 1, common on curved ground): the floors bisect up to it, above 1. Found by the
    metrics_compared study, whose job t1-p009 (this one) failed when its first raised floor,
    1.002, was refused as a min_fac above 1."""
    from planners.studies.definition import study_from_dict
    from planners.studies.runner import run_job

    study = study_from_dict({
        "scenario": "paper_base_1", "terrains": ["sinusoid:A=0.3,a=0.5,B=0.3,b=0.5"],
        "planners": ["search"], "max_expansions": 60, "time_limit": 600.0,
        "pair": [{"start": [3.636400902455758, 4.811950400663443, 170.1463729762638],
                  "goal": [4.572101796109635, -3.5123598776750207]}]})
    row, raised = run_job(study, study.jobs()[0])
    assert row["status"] == "reached", row["error"]  # was "error"
    floors, ceiling = raised.metadata["floors"], raised.normalized_fac[0]
    assert ceiling > 1.0 and floors[0] + (ceiling - floors[0]) / 2 > 1.0  # the first raise
    counts = raised.metadata["search"]
    assert counts["expansions_all_floors"] > raised.metadata["solutions"][0]["expansions"]
    assert raised.normalized_fac.min() == pytest.approx(floors[-1])
    assert PlannerConfig(min_fac=1.5).min_fac == 1.5
    for bad in (-0.1, math.inf, math.nan):
        with pytest.raises(InputError, match="min_fac is out of range"):
            PlannerConfig(min_fac=bad)


def test_free_and_locked_arms(arm_robot):
    terrain = Sinusoid(A=0.3, a=0.5, B=0.3, b=0.5)
    config = PlannerConfig(first_solution=True, time_limit=600)
    free = planners.plan(arm_robot, terrain, State(0, 0, 0, arm_angles=[0.0, 0.5]), (2.0, 0.5),
                         config)
    assert free.status == "reached" and free.controls.shape[1] == 4
    assert_stable_path(arm_robot, terrain, free, config)
    held = arm_robot.locked([0.0, 0.8])
    locked = planners.plan(held, terrain, State(0, 0, 0), (2.0, 0.5), config)
    assert locked.status == "reached" and locked.controls.shape[1] == 2
    assert_stable_path(held, terrain, locked, config)


def test_lattice_cost_and_bound():
    config = PlannerConfig()
    state = State(1.01, -0.49, 2 * math.pi + 0.01, v=0.41, heading_rate=-0.3,
                  arm_angles=[0.26, -0.1], arm_rates=[0.0, 0.6])
    assert lattice_cell(state, config) == lattice_cell(replace_heading(state, 0.01), config)
    assert lattice_cell(state, config) == (4, -2, 0, 2, -1, 1, 0, 0, 0)
    assert time_to_go(State(3.0, 4.0, 0.0), (0.0, 0.0), config) == pytest.approx(
        (5.0 - config.goal_radius) / config.v_max)
    assert time_to_go(State(0.1, 0.0, 0.0), (0.0, 0.0), config) == 0.0


def replace_heading(state: State, heading: float) -> State:
    return State(state.x, state.y, heading, state.v, state.heading_rate,
                 arm_angles=state.arm_angles, arm_rates=state.arm_rates)


def test_step_cost_rewards_stability():
    from planners.algorithms.metrics import Child

    config = PlannerConfig(stability_weight=2.0)

    def child(normalized):
        return Child(State(0, 0, 0), None, 1.0, 1, normalized, None)

    assert step_cost(child(1.0), config) == pytest.approx(config.dt)
    assert step_cost(child(1.3), config) == pytest.approx(config.dt)
    assert step_cost(child(0.25), config) == pytest.approx(config.dt * (1 + 2 * 3))
    assert step_cost(child(0.0), config) == pytest.approx(config.dt * (1 + 2 * 99))
    assert step_cost(child(0.25), replace(config, metric="distance")) == pytest.approx(config.dt)


def test_cost_to_go_goes_round_the_ridge(base_robot):
    terrain = ridge_map()
    guide = CostToGo(base_robot, terrain, State(-2.5, -1.5, 0.0), (2.5, -1.5),
                     PlannerConfig(contact=LATERAL))
    across = guide(-2.5, -1.5)
    assert across > 5.0 / PlannerConfig().v_max * 1.2  # longer than straight across
    assert guide(2.5, -1.5) == pytest.approx(0.0, abs=0.5)
    assert guide(0.0, -3.0) > across / 2  # on the ridge: far round it, or no way at all


def test_planner_names_are_checked():
    with pytest.raises(Exception, match="planner must be one of"):
        PlannerConfig(planner="astar")
    with pytest.raises(Exception, match="that is a node metric"):
        PlannerConfig(planner="fac")
    assert planners.PLANNER_NAMES[:2] == ("search", "greedy")
    assert PlannerConfig().planner == "search"
    assert set(planners.STATUSES) >= {"reached", "timeout", "exhausted", "start_unstable",
                                      "out_of_map", "no_feasible_control"}


def test_ctrl_c_in_mm_fac_plan_saves_the_partial_path(tmp_path, monkeypatch, capsys):
    from mm_fac.trajectory import Trajectory
    from planners.algorithms import search
    from planners.cli import main

    real, calls = search.Evaluator.follow, []

    def follow(self, *args, **kwargs):  # every batch of children measured
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(search.Evaluator, "follow", follow)
    out = tmp_path / "run.npz"
    assert main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "8,0", "--arm",
                 "none", "--out", str(out), "--quiet", "--time-limit", "600"]) == 130
    assert "interrupted: the best path so far is saved" in capsys.readouterr().err
    saved = Trajectory.load(out)
    assert saved.status == "interrupted" and saved.n_states > 1
