"""Shared fixtures: the paper robot and its base, the test sinusoid, the wheel offsets, the CLI,
and short trajectories under a constant control.

Also how the suite runs on every core (pytest-xdist, ``-n auto --dist loadgroup`` in
pyproject's ``addopts``; ``-n 0``: one process): the tests that must not overlap, or that share
an expensive fixture, in one group each (:func:`pytest_collection_modifyitems`). The library
compiles its numba kernels one process at a time (:func:`mm_fac.fac.kernels.compile_lock`).
"""


import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from mm_fac.motion.evolution import integrate
from mm_fac.physics.contact import ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Sinusoid

# No wall-clock limits in property tests: hypothesis's default 200 ms deadline per example and
# its too-slow health check fail on a loaded machine. A test's own @settings still set the rest.
settings.register_profile("mm_fac", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("mm_fac")


@pytest.fixture(scope="session")
def arm_robot():
    """The paper's mobile manipulator: base + 2-DOF arm (``load_robot("paper")``)."""
    return load_robot("paper")


@pytest.fixture(scope="session")
def base_robot():
    """The paper's base alone (``load_robot("paper").without_arm()``)."""
    return load_robot("paper").without_arm()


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
            states.append(integrate(terrain, robot.wheels, states[-1], control[None],
                                    dt)[0])
            times.append(times[-1] + dt)
        controls = np.tile(control, (len(states), 1))
        controls[-1] = 0.0
        grid = default_grid(robot, points=grid_points)
        return record_trajectory(robot, terrain, states, controls, np.array(times), grid,
                                 contact, metadata)

    return record


# ------------------------------------------------------------------------- how the suite runs

WHOLE_MODULE_GROUPS = {"test_meshcat_view.py": "meshcat-ports"}
"""Modules whose tests run in one xdist worker, one after the other: the meshcat server tests
take the first free ports from 6000 (ZMQ) and 7000 (HTTP) and check that a stopped server's port
refuses connections. (Modules of this folder's other groups mark themselves: ``ray``,
``notebook-kernels``.)"""


SHARED_FIXTURES = ("ridge_runs", "flat_run", "whole", "bang_bang", "base_result", "arm_result")
"""Module-scoped fixtures that plan or optimise for seconds: the tests that need one run in one
xdist worker, which builds it once (not each worker a copy of its own)."""


def pytest_collection_modifyitems(config, items):
    """xdist groups: the modules of :data:`WHOLE_MODULE_GROUPS` and the tests sharing one of
    the :data:`SHARED_FIXTURES` (directly or through another fixture); marks of a test's own
    come first."""
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        group = WHOLE_MODULE_GROUPS.get(item.path.name)
        shared = [name for name in SHARED_FIXTURES if name in item.fixturenames]
        if group is None and shared:
            group = f"{item.path.stem}::{shared[0]}"
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
