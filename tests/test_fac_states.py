"""FAC of real states: fast == brute, monotone in rho, mirror symmetry, locked arm == 2D."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac import fac
from mm_fac.fac import AccelerationGrid
from mm_fac.measures import Settings, default_grid, flat_ground_fac, normalized_fac, state_fac
from mm_fac.stability import stability_map
from mm_fac.state import State
from mm_fac.terrain import Plane

SMALL_4D = AccelerationGrid.with_arm(points=14)

base_states = st.builds(
    State, x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-np.pi, np.pi),
    v=st.floats(-2, 2), heading_rate=st.floats(-1, 1))
arm_angles = st.lists(st.floats(-np.pi, np.pi), min_size=2, max_size=2)
arm_rates = st.lists(st.floats(-1.5, 1.5), min_size=2, max_size=2)


@settings(max_examples=25, deadline=None)
@given(state=base_states, model=st.sampled_from(["paper", "lateral"]))
def test_fast_equals_brute_2d(base_robot, waves, state, model):
    smap = stability_map(base_robot, waves, state, contact_model=model)
    grid = AccelerationGrid.base()
    assert fac.count(smap.G, smap.h, grid) == fac.count_brute(smap.G, smap.h, grid)


@settings(max_examples=15, deadline=None)
@given(state=base_states, phi=arm_angles, rate=arm_rates)
def test_fast_equals_brute_4d(arm_robot, waves, state, phi, rate):
    state = state.replace(arm_angles=np.array(phi), arm_rates=np.array(rate))
    smap = stability_map(arm_robot, waves, state)
    assert fac.count(smap.G, smap.h, SMALL_4D) == fac.count_brute(smap.G, smap.h, SMALL_4D)


@settings(max_examples=15, deadline=None)
@given(state=base_states, rhos=st.lists(st.floats(0.05, 1.5), min_size=2, max_size=2))
def test_fac_monotone_in_rho(base_robot, waves, state, rhos):
    low, high = sorted(rhos)
    grid = AccelerationGrid.base()
    counts = [state_fac(stability_map(base_robot, waves, state, rho=r), grid) for r in (low, high)]
    assert counts[0] <= counts[1]


@settings(max_examples=15, deadline=None)
@given(state=base_states, phi=arm_angles, rate=arm_rates)
def test_mirror_symmetry(arm_robot, waves, state, phi, rate):
    """Mirroring y (the sinusoid is even in y): y, heading, yaw rate and phi1 change sign."""
    state = state.replace(arm_angles=np.array(phi), arm_rates=np.array(rate))
    mirrored = State(state.x, -state.y, -state.heading, state.v, -state.heading_rate,
                     arm_angles=[-phi[0], phi[1]], arm_rates=[-rate[0], rate[1]])
    grid = AccelerationGrid.with_arm(points=16)
    a = state_fac(stability_map(arm_robot, waves, state), grid)
    b = state_fac(stability_map(arm_robot, waves, mirrored), grid)
    assert a == b


def test_locked_arm_equals_2d_with_the_arms_mass(base_robot, arm_robot, waves):
    """A 4D count with arm accelerations fixed at 0 equals the locked-arm 2D count."""
    state = State(0.4, -1.0, 0.7, 1.0, 0.2, arm_angles=[0.8, -0.4])
    locked = stability_map(arm_robot, waves, state, arm_mode="locked")
    free = stability_map(arm_robot, waves, state)
    base_grid = AccelerationGrid.base(points=60)
    zero_arm = AccelerationGrid((-5.0, -20.0, 0.0, 0.0), (5.0, 20.0, 1.0, 1.0), (60, 60, 2, 2),
                                ("vdot", "heading_accel", "phi1_ddot", "phi2_ddot"))
    # the zero-arm-acceleration slice of the 4D problem: rows with the arm columns kept
    count_4d_slice = fac.count(free.G[:, :2], free.h, base_grid)
    assert count_4d_slice == state_fac(locked, base_grid)
    mask = fac.feasible_mask_2d(free.G, free.h, zero_arm, axes=(0, 1), fixed_index={2: 0, 3: 0})
    assert int(mask.sum()) == state_fac(locked, base_grid)
    # and the arm's mass matters: without it the count differs
    bare = stability_map(base_robot, waves, State(0.4, -1.0, 0.7, 1.0, 0.2))
    assert state_fac(bare, base_grid) != state_fac(locked, base_grid)


def test_flat_ground_normalisation(base_robot):
    s = Settings()
    grid = default_grid(base_robot)
    reference = flat_ground_fac(base_robot, grid, s)
    assert 0 < reference < grid.size
    rest = stability_map(base_robot, Plane(0.0), State(3.0, -2.0, 1.2))
    assert normalized_fac(state_fac(rest, grid), base_robot, grid, s) == 1.0


def test_flat_ground_fac_matches_the_friction_box(base_robot):
    """At rest on flat ground (paper model), the feasible set is |vdot| <= rho g (all wheels
    load-shift linearly) intersected with the yaw-traction limit: count it by hand."""
    grid = AccelerationGrid.base()
    smap = stability_map(base_robot, Plane(0.0), State(0, 0, 0))
    vdot, yaw = np.meshgrid(*grid.axes, indexing="ij")
    m, g, a = base_robot.base_mass, 9.81, 0.6
    izz = base_robot.base_inertia[2, 2]
    normal_front = m * g / 4 - m * vdot * a / (4 * a)
    normal_rear = m * g / 4 + m * vdot * a / (4 * a)
    yaw_traction = izz * yaw / (4 * a)
    t_left, t_right = m * vdot / 4 - yaw_traction, m * vdot / 4 + yaw_traction
    ok = np.ones_like(vdot, dtype=bool)
    for normal in (normal_front, normal_rear):
        for traction in (t_left, t_right):
            ok &= (normal >= -1e-9) & (np.abs(traction) <= 0.7 * normal + 1e-9)
    assert state_fac(smap, grid) == int(ok.sum())  # no grid point lies within 1e-9 of an edge


@pytest.mark.parametrize("model", ["paper", "lateral"])
def test_lateral_fac_vanishes_beyond_the_side_slope_limit(base_robot, model):
    limit = np.arctan(0.7 / 1.7)  # derived in test_contact: uphill wheels slip at rest
    grid = AccelerationGrid.base()
    below = stability_map(base_robot, Plane(limit - np.radians(2), np.pi / 2), State(0, 0, 0),
                          contact_model=model)
    above = stability_map(base_robot, Plane(limit + np.radians(0.5), np.pi / 2), State(0, 0, 0),
                          contact_model=model)
    if model == "lateral":
        assert state_fac(below, grid) > 0
        assert state_fac(above, grid) == 0
    else:  # the paper model drops the side load (residual) and stays feasible
        assert state_fac(above, grid) > 0
