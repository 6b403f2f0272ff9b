"""Two independent paths to the required wrench on every shipped robot: RNEA on the composed
free-flyer model (``required_wrench``) == the chassis' Newton-Euler (``base_wrench``, from
``base_mass``/``base_inertia`` at B) + the arm's reaction (``arm_reaction_wrench``, RNEA on
``arm_model`` carried at the mount)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.motion.kinematics import base_motion
from mm_fac.motion.state import State
from mm_fac.physics import dynamics
from mm_fac.robot.model import load_robot, robot_names
from mm_fac.world.terrain import Sinusoid

TERRAIN = Sinusoid(0.3, 0.5, 0.3, 0.5)
POINTS = load_robot("paper", with_arm=False, visuals=False).wheels
"""The chassis motion comes from the paper base's point contacts: the wrench identity is about
the model's bodies, whatever wheels carry them (rim postures are not solved yet)."""
ROBOTS = {name: load_robot(name, visuals=False) for name in robot_names()}


def _agree(robot, state):
    n_u = 2 + robot.n_arm
    motion = base_motion(TERRAIN, POINTS, State(state.x, state.y, state.heading, state.v,
                                                state.heading_rate), n_controls=n_u)
    whole = dynamics.required_wrench(robot, motion, state)
    parts = dynamics.base_wrench(robot, motion) + dynamics.arm_reaction_wrench(robot, motion,
                                                                              state)
    np.testing.assert_allclose(whole.offset, parts.offset, atol=1e-9)
    np.testing.assert_allclose(whole.gain, parts.gain, atol=1e-9)


@pytest.mark.parametrize("name", sorted(ROBOTS))
@settings(max_examples=8, deadline=None)
@given(pose=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-np.pi, np.pi),
                      st.floats(-1.5, 1.5), st.floats(-1, 1)),
       seed=st.integers(0, 2**32 - 1))
def test_composed_rnea_equals_base_newton_euler_plus_arm_wrench(name, pose, seed):
    robot = ROBOTS[name]
    rng = np.random.default_rng(seed)
    angles = rng.uniform(robot.arm_lower, robot.arm_upper)
    rates = rng.uniform(-1, 1, robot.n_arm)
    _agree(robot, State(*pose, arm_angles=angles, arm_rates=rates))
    _agree(robot.locked(angles), State(*pose))
    if robot.n_arm > 1:
        held = robot.with_free_joints([1], angles)
        _agree(held, State(*pose, arm_angles=angles[:1], arm_rates=rates[:1]))


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_the_base_alone_is_its_newton_euler(name):
    base = ROBOTS[name].without_arm()
    assert base.n_arm == 0 and base.arm_model is None
    assert base.total_mass == pytest.approx(base.base_mass, abs=1e-12)
    _agree(base, State(0.4, -1.0, 0.3, 0.8, 0.2))
