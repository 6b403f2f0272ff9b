"""Shared fixtures: the paper robot and its base, the test sinusoid, the wheel offsets, the CLI,
and short trajectories under a constant control."""

import numpy as np
import pytest

from mm_fac.motion.evolution import integrate
from mm_fac.physics.contact import ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import load_base, load_robot
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Sinusoid


@pytest.fixture(scope="session")
def arm_robot():
    """The paper's mobile manipulator: base + 2-DOF arm (``load_robot("paper")``)."""
    return load_robot("paper")


@pytest.fixture(scope="session")
def base_robot():
    """The paper's base alone (``load_base()``)."""
    return load_base()


@pytest.fixture(scope="session")
def waves():
    """The curved test terrain ``z = 0.3 sin(0.5 x) + 0.3 cos(0.5 y)`` [m]."""
    return Sinusoid(0.3, 0.5, 0.3, 0.5)


@pytest.fixture(scope="session")
def wheel_offsets():
    """The paper base's contact points in B [m], written out (independent of the URDF)."""
    offsets = np.array([[0.6, 0.6, -0.6], [-0.6, 0.6, -0.6], [-0.6, -0.6, -0.6],
                        [0.6, -0.6, -0.6]])
    offsets.setflags(write=False)
    return offsets


@pytest.fixture(scope="session")
def cli():
    """``cli(argv)``: ``mm-fac``'s exit code, also when argparse raises ``SystemExit``."""
    from planners.cli import main

    def run(argv):
        try:
            return main(argv)
        except SystemExit as stop:
            return stop.code

    return run


@pytest.fixture(scope="session")
def record_constant():
    """``record_constant(robot, terrain, state, control, steps, metadata, contact=None)``.

    Integrates ``control`` (held constant) from ``state`` over the step lengths ``steps`` [s]
    and records the states on a 20-point-per-axis grid; the last row of the controls is 0.
    """

    def record(robot, terrain, state, control, steps, metadata, contact=None, grid_points=20):
        contact = contact or ContactModel()
        control = np.asarray(control, dtype=float)
        states, times = [state], [0.0]
        for dt in steps:
            states.append(integrate(terrain, robot.wheel_offsets, states[-1], control[None],
                                    dt)[0])
            times.append(times[-1] + dt)
        controls = np.tile(control, (len(states), 1))
        controls[-1] = 0.0
        grid = default_grid(robot, points=grid_points)
        return record_trajectory(robot, terrain, states, controls, np.array(times), grid,
                                 contact, metadata)

    return record
