"""FAC of real states: fast == brute, monotone in rho, mirror symmetry, locked arm == 2D."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac import fac
from mm_fac.fac import AccelerationGrid
from mm_fac.motion.kinematics import base_motion
from mm_fac.motion.state import State
from mm_fac.physics import dynamics
from mm_fac.physics.contact import ContactModel
from mm_fac.stability.map import default_grid, flat_ground_fac, stability_map, state_fac
from mm_fac.world.terrain import Plane

SMALL_4D = AccelerationGrid.with_arm(points=14)

base_states = st.builds(
    State, x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-np.pi, np.pi),
    v=st.floats(-2, 2), heading_rate=st.floats(-1, 1))
arm_angles = st.lists(st.floats(-np.pi, np.pi), min_size=2, max_size=2)
arm_rates = st.lists(st.floats(-1.5, 1.5), min_size=2, max_size=2)


@settings(max_examples=25, deadline=None)
@given(state=base_states, model=st.sampled_from(["paper", "lateral", "compliant"]))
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


CWC_4D = AccelerationGrid.with_arm(points=30)


@settings(max_examples=10, deadline=None)
@given(state=base_states)
def test_fast_equals_brute_2d_cwc(base_robot, waves, state):
    smap = stability_map(base_robot, waves, state, contact_model="cwc")
    grid = AccelerationGrid.base()
    assert smap.G.shape[0] >= 26
    assert fac.count(smap.G, smap.h, grid) == fac.count_brute(smap.G, smap.h, grid)


@settings(max_examples=8, deadline=None)
@given(state=base_states, phi=arm_angles, rate=arm_rates)
def test_fast_equals_brute_4d_cwc(arm_robot, waves, state, phi, rate):
    state = state.replace(arm_angles=np.array(phi), arm_rates=np.array(rate))
    smap = stability_map(arm_robot, waves, state, contact_model="cwc")
    assert fac.count(smap.G, smap.h, CWC_4D) == fac.count_brute(smap.G, smap.h, CWC_4D)


def test_fast_equals_brute_4d_cwc_bench_states(arm_robot, waves):
    """The benchmark's first states (76-84 rows) at 30 points per axis, and flat ground."""
    from planners.tools.bench import _states

    maps = [stability_map(arm_robot, waves, s, contact_model="cwc") for s in _states(4, 0)]
    maps.append(stability_map(arm_robot, Plane(0.0, 0.0, 0.0), _states(1, 0)[0], "cwc"))
    for smap in maps:
        assert fac.count(smap.G, smap.h, CWC_4D) == fac.count_brute(smap.G, smap.h, CWC_4D)
    assert max(m.G.shape[0] for m in maps) >= 76


@settings(max_examples=15, deadline=None)
@given(state=base_states, rhos=st.lists(st.floats(0.05, 1.5), min_size=2, max_size=2))
def test_fac_monotone_in_rho(base_robot, waves, state, rhos):
    low, high = sorted(rhos)
    grid = AccelerationGrid.base()
    counts = [state_fac(stability_map(base_robot, waves, state, ContactModel(rho=r)), grid)
              for r in (low, high)]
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
    locked = stability_map(arm_robot.locked([0.8, -0.4]), waves, State(0.4, -1.0, 0.7, 1.0, 0.2))
    assert locked.n_controls == 2 and locked.robot.is_locked
    assert default_grid(locked.robot).names == ("vdot", "heading_accel")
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
    s = ContactModel()
    grid = default_grid(base_robot)
    reference = flat_ground_fac(base_robot, grid, s)
    assert 0 < reference < grid.size
    rest = stability_map(base_robot, Plane(0.0), State(3.0, -2.0, 1.2))
    assert state_fac(rest, grid) == reference  # at rest on flat ground: the reference itself
    # the map's own count and normalisation use the same default grid and contact model
    assert rest.fac() == state_fac(rest, grid) and rest.normalized_fac() == 1.0


def test_flat_ground_fac_matches_the_friction_box(base_robot):
    """At rest on flat ground (paper model), the feasible set is |vdot| <= rho g (all wheels
    load-shift linearly) intersected with the yaw-traction limit: count it by hand."""
    grid = AccelerationGrid.base()
    smap = stability_map(base_robot, Plane(0.0), State(0, 0, 0), "lateral")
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


LOCKED_STATES = [
    (State(0.4, -1.0, 0.7, 1.0, 0.2), [0.8, -0.4]),
    (State(-2.0, 1.5, -2.0, -0.7, -0.5), [2.5, 1.2]),
    (State(1.0, 2.0, 3.0), [0.0, 0.0]),
    (State(-0.3, 0.9, 1.4, 1.8, 0.9), [-1.3, 2.9]),
    (State(2.7, -2.2, -0.6, -1.5, 0.4), [3.0, -2.0]),
]


@pytest.mark.parametrize(("base_state", "angles"), LOCKED_STATES)
def test_locked_arm_is_the_free_arm_with_zero_joint_accelerations(base_state, angles, arm_robot,
                                                                waves):
    """``robot.locked(phi)`` at a state == the free arm at phi, rates 0, phi_ddot = 0.

    The free map's constraints are affine in ``u = (vdot, heading_accel, phi_ddot)``; with the
    arm's rates zero and its accelerations zero, only the first two columns act, and the bounds
    are the same: the locked robot (reduced Pinocchio model, arm joints fixed) must give exactly
    these rows. And its required wrench still splits into base + arm reaction (eq. 37-38).
    """
    locked_robot = arm_robot.locked(angles)
    assert locked_robot.n_arm == 0 and locked_robot.is_locked
    np.testing.assert_allclose(locked_robot.held_arm_angles, angles, atol=1e-15)
    assert locked_robot.total_mass == pytest.approx(arm_robot.total_mass, rel=1e-12)
    np.testing.assert_allclose(locked_robot.com(()), arm_robot.com(angles), rtol=1e-12, atol=1e-12)

    free_state = base_state.replace(arm_angles=np.array(angles), arm_rates=np.zeros(2))
    free_map = stability_map(arm_robot, waves, free_state)
    locked_map = stability_map(locked_robot, waves, base_state)
    assert locked_map.G.shape == (free_map.G.shape[0], 2)
    for locked_rows, free_g, free_h in ((locked_map.constraints, free_map.G, free_map.h),
                                        (locked_map.tipover, free_map.tipover_G,
                                         free_map.tipover_h)):
        np.testing.assert_allclose(locked_rows.G, free_g[:, :2], rtol=1e-9,
                                   atol=1e-9 * np.abs(free_g).max())
        np.testing.assert_allclose(locked_rows.h, free_h, rtol=1e-9,
                                   atol=1e-9 * np.abs(free_h).max())
    assert locked_map.constraints.names == free_map.constraints.names

    motion = base_motion(waves, locked_robot.wheels, base_state)
    whole = dynamics.required_wrench(locked_robot, motion, base_state)
    parts = (dynamics.base_wrench(locked_robot, motion)
             + dynamics.arm_reaction_wrench(locked_robot, motion, base_state))
    assert whole.gain.shape == (6, 2)
    scale = 1.0 + np.abs(whole.offset).max()
    np.testing.assert_allclose(whole.offset, parts.offset, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(whole.gain, parts.gain, rtol=1e-9, atol=1e-9 * scale)
    # the locked arm's reaction is the free arm's with zero joint accelerations
    free_motion = base_motion(waves, arm_robot.wheels, free_state)
    free_arm = dynamics.arm_reaction_wrench(arm_robot, free_motion, free_state)
    locked_arm = dynamics.arm_reaction_wrench(locked_robot, motion, base_state)
    assert np.abs(locked_arm.offset).max() > 1.0  # the arm's weight at least
    np.testing.assert_allclose(locked_arm.offset, free_arm.offset, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(locked_arm.gain, free_arm.gain[:, :2], rtol=1e-9,
                               atol=1e-9 * scale)


def test_every_locked_configuration_has_one_normaliser_the_arm_held_at_home(arm_robot):
    grid = AccelerationGrid.base()
    home = flat_ground_fac(arm_robot.locked(arm_robot.arm_home), grid)
    for angles_deg in ([0, 90], [90, 0], [45, -90]):
        held = arm_robot.locked(np.radians(angles_deg))
        assert flat_ground_fac(held, grid) == home
        # its own flat-ground count differs: held elsewhere, the arm moves the CoM
        rest = stability_map(held, Plane(0.0), State(0.0, 0.0, 0.0))
        assert rest.normalized_fac(grid) == state_fac(rest, grid) / home
    assert {state_fac(stability_map(arm_robot.locked(np.radians(a)), Plane(0.0), State(0, 0, 0)),
                      grid) for a in ([0, 0], [0, 90], [45, -90])} != {home}
