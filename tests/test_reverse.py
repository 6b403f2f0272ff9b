"""Reverse driving: the uphill start, the drive's limits after a step, where v_min comes from."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planners
from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.robot.drive import Drive
from mm_fac.stability.map import default_grid, stability_map
from mm_fac.world.spec import parse_terrain
from planners import PlannerConfig
from planners.algorithms.config import default_v_min, drive_rows, limit_rows, resolve_v_min
from planners.algorithms.expansion import creep_rows
from planners.algorithms.search import lattice_cell, time_to_go, turn_time
from planners.experiments.scenario import load_scenario

PAPER_TERRAIN = "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"
"""paper_base_1's terrain (the default study's)."""

UPHILL = State(-1.2, -math.pi - 1.2, math.radians(45.0))
"""At rest on paper_base_1's terrain, facing straight up a 24 deg slope (the steepest ascent
there is along 45 deg): under the default (lateral) model every stable control rolls it back."""

DOWNHILL_GOAL = (-math.pi, -2.0 * math.pi)
"""The valley floor behind :data:`UPHILL`, 2.7 m down the slope."""


def stable_grid_points(smap, grid):
    """The (vdot, heading_accel) points of ``grid`` in the stability map's feasible set."""
    points = np.stack([a.ravel() for a in np.meshgrid(*grid.axes, indexing="ij")], axis=1)
    return points[np.all(points @ smap.G.T <= smap.h, axis=1)]


def test_every_stable_control_of_the_uphill_start_rolls_it_back(base_robot):
    grid = default_grid(base_robot)
    smap = stability_map(base_robot, parse_terrain(PAPER_TERRAIN), UPHILL, PlannerConfig().contact)
    stable = stable_grid_points(smap, grid)
    assert stable.shape[0] == smap.fac(grid) > 0  # stable at rest: FAC > 0
    assert stable[:, 0].max() < 0  # but no stable control keeps it still or drives it forward


@pytest.fixture(scope="module")
def uphill_runs(base_robot):
    terrain = parse_terrain(PAPER_TERRAIN)
    config = PlannerConfig(first_solution=True, time_limit=600)  # a safety net
    return terrain, config, {
        "reverse": planners.plan(base_robot, terrain, UPHILL, DOWNHILL_GOAL, config),
        "forward": planners.plan(base_robot, terrain, UPHILL, DOWNHILL_GOAL,
                                 dataclasses.replace(config, reverse=False))}


def test_reversing_the_uphill_start_reaches_the_goal_forward_only_cannot_start(
        base_robot, uphill_runs):
    terrain, config, runs = uphill_runs
    back, stuck = runs["reverse"], runs["forward"]
    assert back.status == "reached"
    assert back.metadata["planner_config"]["v_min"] == -config.v_max  # resolved and recorded
    assert back.v.min() < 0 and back.v[0] == 0
    for k in range(back.n_states - 1):  # every state stable, its control within the limits
        state = back.state(k)
        assert stability_map(base_robot, terrain, state, config.contact).forces.feasible(
            back.controls[k]), k
        assert limit_rows(base_robot, state, config).feasible(back.controls[k]), k
    assert back.normalized_fac.min() > 0
    assert stuck.status == "exhausted" and stuck.n_states == 1
    assert "it can only roll back, below v_min" in stuck.metadata["message"]
    assert "reversing is off" in stuck.metadata["message"]
    assert stuck.metadata["planner_config"]["v_min"] == 0.0


def limited(robot, **limits):
    """``robot`` with a skid drive of the paper base's track and the given limits."""
    return dataclasses.replace(robot, drive=Drive("skid", track=1.2, **limits))


def test_a_control_breaking_a_wheel_speed_after_the_step_is_cut_one_within_is_kept(base_robot):
    robot = limited(base_robot, max_wheel_speed=0.8)
    config = PlannerConfig(dt=0.2)
    state = State(0.0, 0.0, 0.0, v=0.5, heading_rate=0.2)
    # after the step v' = 0.5 + 0.2 vdot, rate' = 0.2 + 0.2 heading_accel; the right wheel
    # rolls at v' + 0.6 rate'
    assert limit_rows(robot, state, config).feasible([0.5, 0.0])  # 0.6 + 0.12 = 0.72
    rows = limit_rows(robot, state, config)
    assert rows.violated([1.0, 0.0]) == [  # 0.7 + 0.12 = 0.82 > 0.8
        "drive: right wheel speed + <= max_wheel_speed after the step"]
    assert limit_rows(robot, state, config).violated([0.0, 2.0]) == [  # 0.5 + 0.6 * 0.6 = 0.86
        "drive: right wheel speed + <= max_wheel_speed after the step"]
    assert limit_rows(base_robot, state, config).feasible([1.0, 2.0])  # the paper's: no limits
    assert drive_rows(base_robot, state, config.dt).n_rows == 0


@settings(max_examples=80)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-5, 5), st.floats(-5, 5))
def test_limit_rows_hold_exactly_the_drive_limits_after_the_step(base_robot, v, rate, vdot,
                                                                 accel):
    wheel, speed, turn, dt = 0.8, 0.7, 0.9, 0.2
    robot = limited(base_robot, max_wheel_speed=wheel, max_speed=speed, max_heading_rate=turn)
    config = PlannerConfig(dt=dt, v_max=5.0, heading_rate_max=5.0)
    after_v, after_rate = v + vdot * dt, rate + accel * dt
    margins = [wheel - abs(after_v) - 0.6 * abs(after_rate), speed - abs(after_v),
               turn - abs(after_rate), after_v + 5.0]  # and v_min = -v_max
    if min(abs(m) for m in margins) < 1e-9:
        return  # on a boundary: rounding decides
    rows = limit_rows(robot, State(0.0, 0.0, 0.0, v=v, heading_rate=rate), config)
    assert rows.feasible([vdot, accel]) == (min(margins) > 0)


def test_v_min_an_explicit_value_wins_else_the_robot_and_the_planner(base_robot):
    still = dataclasses.replace(base_robot, drive=Drive("skid", track=1.2, reverse=False))
    assert default_v_min(base_robot, PlannerConfig()) == -1.0
    assert default_v_min(base_robot, PlannerConfig(v_max=0.6)) == -0.6
    assert default_v_min(base_robot, PlannerConfig(v_min=-0.3)) == -0.3  # explicit wins
    assert default_v_min(base_robot, PlannerConfig(v_min=0.0)) == 0.0
    assert default_v_min(base_robot, PlannerConfig(reverse=False)) == 0.0
    assert default_v_min(still, PlannerConfig()) == 0.0  # a drive that does not reverse
    assert default_v_min(still, PlannerConfig(reverse=True)) == 0.0
    assert default_v_min(base_robot, PlannerConfig(planner="greedy")) == 0.0  # the paper's
    assert default_v_min(base_robot, PlannerConfig(planner="greedy", reverse=True)) == -1.0
    resolved = resolve_v_min(base_robot, PlannerConfig())
    assert resolved.v_min == -1.0 and resolved.as_dict()["v_min"] == -1.0
    assert resolve_v_min(base_robot, resolved) is resolved
    with pytest.raises(InputError, match="contradict"):
        PlannerConfig(v_min=-0.5, reverse=False)
    # a drive that does not reverse cuts reversing even with an explicit v_min < 0
    state = State(0.0, 0.0, 0.0)
    assert limit_rows(still, state, PlannerConfig(v_min=-1.0)).violated([-1.0, 0.0]) == [
        "drive: v >= 0 (no reverse) after the step"]


def test_the_turn_term_lets_a_reversing_robot_back_towards_the_goal(base_robot):
    back = resolve_v_min(base_robot, PlannerConfig())
    ahead = resolve_v_min(base_robot, PlannerConfig(reverse=False))
    assert turn_time(0.0, math.pi, ahead) == pytest.approx(math.pi)  # turn round
    assert turn_time(0.0, math.pi, back) == pytest.approx(0.0)  # or back
    assert turn_time(0.0, 0.5 * math.pi, back) == pytest.approx(0.5 * math.pi)
    assert turn_time(0.0, 0.75 * math.pi, back) == pytest.approx(0.25 * math.pi)
    far = State(3.0, 4.0, 0.0)  # 5 m: the bound divides by the top speed, forward or reverse
    assert time_to_go(far, (0.0, 0.0), back) == pytest.approx((5 - 0.25) / 1.0)
    assert time_to_go(far, (0.0, 0.0), PlannerConfig(v_min=-2.0)) == pytest.approx(4.75 / 2)


def test_the_lattice_and_the_slow_candidates_cover_reverse_speeds(base_robot):
    config = PlannerConfig()
    cells = {v: lattice_cell(State(0.0, 0.0, 0.0, v=v), config)[3]
             for v in (-0.5, -0.1, 0.0, 0.1, 0.5)}
    assert cells == {-0.5: -2, -0.1: 0, 0.0: 0, 0.1: 0, 0.5: 2}
    state = State(0.0, 0.0, 0.0, v=-0.5)
    creep = creep_rows(base_robot, state, 0.2, reverses=True)
    assert creep.feasible([2.5, 0.0]) and creep.feasible([2.9, 0.0])  # v' = 0, 0.08
    assert not creep.feasible([0.0, 0.0])  # still reversing at 0.5 m/s: not slow
    assert creep_rows(base_robot, state, 0.2).feasible([0.0, 0.0])  # forward only: v' <= 0.1


def test_reversing_is_switched_off_from_a_scenario_a_study_and_the_command_line(tmp_path):
    from planners.cli import build_parser
    from planners.cli.options import scenario_from_args
    from planners.cli.study import study_data

    text = load_scenario("paper_base_1").source
    path = tmp_path / "forward.toml"
    path.write_text(open(text).read().replace("[planner]\n", "[planner]\nreverse = false\n"))
    assert load_scenario(path).planner.reverse is False
    assert load_scenario("paper_base_1").planner.reverse is None
    args = build_parser().parse_args(["plan", "--scenario", "paper_base_1", "--no-reverse",
                                      "--out", str(tmp_path / "x.npz")])
    assert scenario_from_args(args).planner.reverse is False
    args = build_parser().parse_args(["study", "--no-reverse", "--pairs", "2"])
    data, _, _ = study_data(args)
    study = planners.study_from_dict(data)
    assert study.scenario_settings().planner.reverse is False
    plain = planners.study_from_dict(study_data(build_parser().parse_args(["study"]))[0])
    assert plain.scenario_settings().planner.reverse is None
