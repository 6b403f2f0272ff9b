"""The OMPL peers (the [ompl] extra): reaching, stability of every step, repeatability, errors."""

import json
import math
import signal
import sys
from importlib.util import find_spec

import numpy as np
import pytest

import planners
from mm_fac.errors import InputError, MissingExtraError
from mm_fac.motion.evolution import integrate
from mm_fac.motion.state import State
from mm_fac.stability.map import stability_map
from mm_fac.world.terrain import Plane
from planners.algorithms import ompl_peer
from planners.algorithms.config import PlannerConfig, limit_rows

needs_ompl = pytest.mark.skipif(find_spec("ompl") is None,
                                reason="the [ompl] extra is not installed")

FLAT = Plane(0.0)
GOAL = (3.0, 0.0)


def rrt(**settings):
    """RRT bounded by a propagation budget (repeatable), the wall clock only as a safety."""
    return PlannerConfig(planner="ompl-rrt", time_limit=120.0, **settings)


@pytest.fixture(scope="module")
def flat_run(base_robot):
    return ompl_peer.plan(base_robot, FLAT, State(0, 0, 0), GOAL, rrt(max_expansions=3000))


def assert_stable_steps(robot, terrain, trajectory, config):
    """Every state has FAC > 0 and its applied control stable and within the limits."""
    assert np.all(trajectory.fac > 0)
    contact = trajectory.info.contact
    for k in range(trajectory.n_states - 1):
        state, u = trajectory.state(k), trajectory.controls[k]
        assert stability_map(robot, terrain, state, contact).forces.feasible(u), k
        assert limit_rows(robot, state, config).feasible(u), k


@needs_ompl
def test_rrt_reaches_a_goal_on_flat_ground_with_stable_steps(base_robot, flat_run):
    tr = flat_run
    meta = tr.metadata
    assert tr.status == "reached", meta["message"]
    assert meta["planner"] == "ompl-rrt" and meta["ompl"]["planner"] == "RRT"
    assert meta["steps"] == tr.n_states - 1 >= 15  # 3 m at <= 1 m/s, 0.2 s steps, from rest
    assert math.hypot(tr.x[-1] - GOAL[0], tr.y[-1] - GOAL[1]) <= 0.25
    assert_stable_steps(base_robot, FLAT, tr, rrt())
    assert meta["ompl"]["verified"] and meta["ompl"]["unstable_steps"] == []
    assert 0 < meta["ompl"]["projected"] <= meta["ompl"]["propagations"] <= 3000


@needs_ompl
def test_the_recorded_path_is_the_evolution_model_of_its_controls(base_robot, flat_run):
    tr = flat_run
    assert tr.metadata["ompl"]["max_state_deviation"] == 0.0  # re-integration == OMPL's path
    np.testing.assert_allclose(np.diff(tr.time), 0.2)
    for k in range(tr.n_states - 1):
        after = integrate(FLAT, base_robot.wheels, tr.state(k), tr.controls[k], 0.2)[0]
        expected = [after.x, after.y, after.heading, after.v, after.heading_rate]
        got = [tr.x[k + 1], tr.y[k + 1], tr.heading[k + 1], tr.v[k + 1], tr.heading_rate[k + 1]]
        np.testing.assert_allclose(got, expected, atol=1e-9)


@needs_ompl
def test_the_same_seed_repeats_the_path_and_another_seed_does_not(base_robot):
    def run(seed):
        return ompl_peer.plan(base_robot, FLAT, State(0, 0, 0), GOAL,
                              rrt(max_expansions=50, seed=seed))

    first, again, other = run(0), run(0), run(1)
    assert first.metadata["stopped_by"] == "max_expansions"
    assert first.metadata["ompl"]["propagations"] == 50
    for field in ("x", "y", "heading", "controls"):
        np.testing.assert_array_equal(getattr(first, field), getattr(again, field))
    assert first.n_states != other.n_states or not np.array_equal(first.x, other.x)


@needs_ompl
@pytest.mark.parametrize("planner, name", [("ompl-kpiece", "KPIECE1"), ("ompl-est", "EST")])
def test_kpiece_and_est_run_through_the_dispatcher(base_robot, planner, name):
    config = PlannerConfig(planner=planner, time_limit=120.0, max_expansions=120)
    tr = planners.plan(base_robot, FLAT, State(0, 0, 0), GOAL, config)
    meta = tr.metadata
    assert meta["planner"] == planner and meta["ompl"]["planner"] == name
    assert tr.status in ("reached", "timeout") and tr.n_states > 1
    assert meta["ompl"]["verified"]
    assert_stable_steps(base_robot, FLAT, tr, config)


@needs_ompl
def test_an_unstable_start_is_reported_without_planning(base_robot):
    tr = ompl_peer.plan(base_robot, Plane(1.3), State(0, 0, 0), GOAL, rrt())
    assert tr.status == "start_unstable" and tr.n_states == 1 and tr.fac[0] == 0
    assert "propagations" not in tr.metadata["ompl"]


@needs_ompl
def test_progress_is_reported_and_ctrl_c_returns_the_partial_path(base_robot, monkeypatch):
    monkeypatch.setattr(ompl_peer, "PROGRESS_INTERVAL", 0.0)
    calls = []

    def progress(propagations, distance, fac):
        calls.append((propagations, distance, fac))
        if len(calls) == 30:
            signal.raise_signal(signal.SIGINT)

    tr = ompl_peer.plan(base_robot, FLAT, State(0, 0, 0), GOAL, rrt(max_expansions=500),
                        progress=progress)
    assert tr.status == "interrupted" and tr.metadata["stopped_by"] == "interrupted"
    assert len(calls) == 30 and tr.metadata["ompl"]["propagations"] < 500
    counts = [c[0] for c in calls]
    assert counts == sorted(counts)
    assert calls[-1][1] < math.hypot(*GOAL) and 0 < calls[-1][2] <= 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@needs_ompl
def test_an_error_in_a_callback_is_raised_after_ompl_returns(base_robot, monkeypatch):
    monkeypatch.setattr(ompl_peer, "PROGRESS_INTERVAL", 0.0)

    def progress(propagations, distance, fac):
        raise ValueError("from the progress callback")

    with pytest.raises(ValueError, match="from the progress callback"):
        ompl_peer.plan(base_robot, FLAT, State(0, 0, 0), GOAL, rrt(max_expansions=50),
                       progress=progress)


def test_a_missing_extra_is_a_clear_input_error(base_robot, monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)  # "import ompl" now fails
    with pytest.raises(MissingExtraError, match=r"pip install 'mm_fac\[ompl\]'") as caught:
        planners.plan(base_robot, FLAT, State(0, 0, 0), GOAL, rrt())
    assert isinstance(caught.value, InputError)
    assert caught.value.extra == "ompl" and "'ompl-rrt'" in str(caught.value)


def test_only_the_ompl_planners_run_here(base_robot):
    with pytest.raises(InputError, match="ompl-rrt"):
        ompl_peer.plan(base_robot, FLAT, State(0, 0, 0), GOAL, PlannerConfig(planner="search"))


@needs_ompl
def test_a_study_runs_ompl_on_its_pairs(tmp_path):
    from planners.cli import main
    from planners.studies.definition import random_pairs

    assert main(["study", "--pairs", "2", "--planner", "ompl-rrt", "--max-expansions", "30",
                 "--time-limit", "600", "--quiet", "--out", str(tmp_path), "--workers", "1"]) == 0
    (row,) = json.loads((tmp_path / "summary.json").read_text())["summary"]
    runs = [json.loads(p.read_text()) for p in sorted((tmp_path / "jobs").glob("*.json"))]
    assert row["planner"] == "ompl-rrt" and row["pairs"] == len(runs) == 2
    assert sum(row["statuses"].values()) == 2
    assert row["reached"] == row["statuses"].get("reached", 0)
    for run, (start, goal) in zip(runs, random_pairs(30, 0), strict=False):
        assert run["planner"] == "ompl-rrt"
        assert [run["start_x"], run["start_y"], run["start_heading"]] == list(start)
        assert [run["goal_x"], run["goal_y"]] == list(goal)
