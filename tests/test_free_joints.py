"""Arms with more joints: a selection of free joints, the others held (Robot.with_free_joints)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.fac import AccelerationGrid
from mm_fac.motion import kinematics
from mm_fac.motion.state import State
from mm_fac.physics import dynamics
from mm_fac.robot.model import RobotSpec, load_robot
from mm_fac.stability.map import default_grid, stability_map
from mm_fac.world.terrain import Sinusoid

Z1 = load_robot("paper_z1")
TERRAIN = Sinusoid(0.3, 0.5, 0.3, 0.5)


def _angles(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(Z1.arm_lower, Z1.arm_upper)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.integers(0, 5), min_size=1, max_size=5, unique=True),
       st.integers(0, 2**32 - 1))
def test_composed_rnea_equals_base_plus_arm_wrench_for_any_selection(free, seed):
    """The whole robot's floating-base RNEA == the chassis' Newton-Euler + the arm's wrench, and
    both equal the full z1's with the held joints at rest (their rates and accelerations 0)."""
    rng = np.random.default_rng(seed)
    angles, rates = _angles(rng), rng.uniform(-1, 1, 6)
    free = sorted(free)
    rates[[i for i in range(6) if i not in free]] = 0.0
    robot = Z1.with_free_joints([Z1.arm_joint_names[i] for i in free], angles)
    assert robot.n_arm == len(free) and len(robot.held_joints) == 6 - len(free)
    state = State(*rng.uniform(-3, 3, 2), rng.uniform(-3, 3), 0.7, 0.3,
                  arm_angles=angles[free], arm_rates=rates[free])
    motion = kinematics.base_motion(TERRAIN, robot.wheels, state,
                                    n_controls=2 + len(free))
    composed = dynamics.required_wrench(robot, motion, state)
    split = dynamics.base_wrench(robot, motion) + dynamics.arm_reaction_wrench(robot, motion,
                                                                              state)
    np.testing.assert_allclose(composed.offset, split.offset, atol=1e-9)
    np.testing.assert_allclose(composed.gain, split.gain, atol=1e-9)
    whole = State(state.x, state.y, state.heading, 0.7, 0.3, arm_angles=angles, arm_rates=rates)
    full_motion = kinematics.base_motion(TERRAIN, Z1.wheels, whole, n_controls=8)
    full = dynamics.required_wrench(Z1, full_motion, whole)
    np.testing.assert_allclose(composed.offset, full.offset, atol=1e-9)
    np.testing.assert_allclose(composed.gain, full.gain[:, [0, 1, *(2 + i for i in free)]],
                               atol=1e-9)


def test_holding_every_joint_gives_the_locked_count():
    rng = np.random.default_rng(5)
    angles = _angles(rng)
    state = State(1.0, -2.0, 0.4, 0.6, 0.2)
    held = Z1.with_free_joints([], angles)
    locked = Z1.locked(angles)
    grid = AccelerationGrid.base()
    assert held.n_arm == 0 and held.is_locked
    assert stability_map(held, TERRAIN, state).fac(grid) == \
        stability_map(locked, TERRAIN, state).fac(grid) > 0
    assert Z1.with_free_joints(range(1, 7)) is Z1  # every joint free: the robot itself


def test_two_free_joints_count_exactly_in_4d_and_name_their_axes():
    angles = np.radians([10, 20, -30, 5, 15, 25])
    robot = Z1.with_free_joints(["joint2", 3], angles)
    assert robot.arm_joint_names == ("joint2", "joint3")
    grid = default_grid(robot, points=20)
    assert grid.names == ("vdot", "heading_accel", "joint2_ddot", "joint3_ddot")
    state = State(1.0, -2.0, 0.4, 0.6, 0.2, arm_angles=angles[1:3], arm_rates=[0.3, -0.2])
    smap = stability_map(robot, TERRAIN, state)
    assert smap.fac(grid) == smap.fac(grid, method="brute") > 0
    # held joints move with the chassis: holding joint1 elsewhere changes the count
    other = Z1.with_free_joints(["joint2", "joint3"], np.radians([90, 20, -30, 5, 15, 25]))
    assert stability_map(other, TERRAIN, state).fac(grid) != smap.fac(grid)


def test_a_selection_rebuilds_from_its_spec_and_locks_again():
    angles = np.radians([10, 20, -30, 5, 15, 25])
    robot = Z1.with_free_joints([2, 3], angles)
    rebuilt = RobotSpec.from_dict(robot.spec.as_dict()).load()
    assert rebuilt.name == robot.name and rebuilt.held_joints == robot.held_joints
    locked = robot.locked(angles[1:3])
    assert locked.spec.free_joints == () and locked.spec.load().n_arm == 0
    np.testing.assert_allclose(locked.spec.held, angles)
    reference = robot.reference_robot  # the same selection, held joints at home
    assert reference.arm_joint_names == robot.arm_joint_names
    assert all(a == 0.0 for _, a in reference.held_joints)


def test_bad_selections():
    with pytest.raises(InputError, match="no arm joint 'elbow'"):
        Z1.with_free_joints(["elbow"])
    with pytest.raises(InputError, match=r"outside 1\.\.6"):
        Z1.with_free_joints([7])
    with pytest.raises(InputError, match="repeat"):
        Z1.with_free_joints(["joint2", 2])
    with pytest.raises(InputError, match="outside the joint limits"):
        Z1.with_free_joints([1], [0, 0, 1.0, 0, 0, 0])  # joint3 only goes down to 0
    with pytest.raises(InputError, match="held already"):
        Z1.with_free_joints([1, 2]).with_free_joints([1])


def test_planning_z1_with_two_free_joints_records_a_rebuildable_selection(tmp_path):
    from mm_fac.trajectory import Trajectory
    from planners import load_scenario
    from planners.experiments.runs import run_plan

    scenario = load_scenario("z1_mobile_manipulator").with_planner(  # work-bounded, no guide map
        max_expansions=10, guide_cell=0.0, time_limit=600.0)
    planned = run_plan(scenario, "fac", "free")
    assert planned.metadata["fac_exact"] is True and planned.controls.shape[1] == 4
    planned.save(tmp_path / "z1.npz")
    robot = Trajectory.load(tmp_path / "z1.npz").info.rebuild()[0]
    assert robot.arm_joint_names == ("joint2", "joint3") and len(robot.held_joints) == 4
    for k in range(planned.n_steps):  # every state stable under its recorded control
        smap = stability_map(robot, TERRAIN, planned.state(k))
        assert smap.fac() > 0 and smap.constraints.feasible(planned.controls[k])


def test_a_locked_selection_normalises_against_the_whole_arm_locked_at_home():
    angles = np.radians([10, 30, -60, 0, 0, 0])
    locked = Z1.with_free_joints(["joint2", "joint3"], angles).locked(angles[1:3])
    assert locked.unlocked_robot is Z1 and locked.held_joints == ()
    state = State(1.0, -2.0, 0.4, 0.6, 0.2)
    smap = stability_map(locked, TERRAIN, state)
    direct = stability_map(Z1.locked(angles), TERRAIN, state)
    assert smap.fac() == direct.fac() > 0
    assert smap.normalized_fac() == direct.normalized_fac()  # one reference: z1 locked at home


def test_a_home_outside_the_limits_is_clipped_into_them():
    """The panda's joint 4 only goes up to -0.07 rad: its home (and a reference) too."""
    panda = load_robot("paper_panda")
    assert np.all(panda.arm_lower <= panda.arm_home) and np.all(panda.arm_home <= panda.arm_upper)
    assert panda.arm_home[3] == panda.arm_upper[3] < 0
    angles = np.radians([0, 20, 0, -90, 0, 100, 45])
    robot = panda.with_free_joints(["panda_joint2"], angles)
    state = State(1.0, -2.0, 0.4, 0.6, 0.2, arm_angles=angles[1:2], arm_rates=[0.0])
    assert stability_map(robot, TERRAIN, state).normalized_fac(default_grid(robot)) > 0


def test_the_normalised_estimate_covers_the_exact_value(monkeypatch):
    """With the exact budget lowered, a 4-D FAC is estimated: its interval (the state's and
    the reference's estimates each at 97.5 %) holds the exact normalised FAC, and its count is
    the one mm-fac fac reports."""
    from mm_fac import fac
    from mm_fac.stability.map import fac_is_exact, normalized_estimate

    robot = Z1.with_free_joints(["joint2", "joint3"], np.radians([10, 30, -60, 0, 0, 0]))
    grid = default_grid(robot, points=30)
    state = State(1.0, -2.0, 0.4, 0.6, 0.2, arm_angles=np.radians([30, -60]), arm_rates=[0, 0])
    exact = stability_map(robot, TERRAIN, state).normalized_fac(grid)
    monkeypatch.setitem(fac.COUNT_LIMITS, "fast", 10)
    assert not fac_is_exact(grid)
    misses = 0
    for seed in range(20):
        estimate = normalized_estimate(stability_map(robot, TERRAIN, state), grid, seed=seed)
        assert not estimate.exact and estimate.count is not None
        low, high = estimate.interval
        misses += not low <= exact <= high
        assert estimate.value == pytest.approx(estimate.count.count / estimate.reference.count)
    assert misses <= 3  # at 95 %: P(4 or more of 20) < 0.016
