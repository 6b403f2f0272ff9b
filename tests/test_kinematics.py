"""Base kinematics against finite differences of the posture along an integrated motion."""

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.motion import posture
from mm_fac.motion.kinematics import base_motion
from mm_fac.motion.state import State
from mm_fac.world.terrain import Plane


def _rhs(terrain, offsets, s, u):
    """Unicycle of mm_fac.conventions: s = (x, y, heading, v, heading_rate)."""
    pose = posture.exact(terrain, offsets, s[0], s[1], s[2])
    cp = np.cos(float(pose.pitch))
    return np.array([s[3] * cp * np.cos(s[2]), s[3] * cp * np.sin(s[2]), s[4], u[0], u[1]])


def _integrate(terrain, offsets, s, u, dt, steps=4):
    h = dt / steps
    for _ in range(steps):
        k1 = _rhs(terrain, offsets, s, u)
        k2 = _rhs(terrain, offsets, s + 0.5 * h * k1, u)
        k3 = _rhs(terrain, offsets, s + 0.5 * h * k2, u)
        k4 = _rhs(terrain, offsets, s + h * k3, u)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def _pose(terrain, offsets, s):
    p = posture.exact(terrain, offsets, s[0], s[1], s[2])
    com = np.array([s[0], s[1], float(p.z)])
    return com, p.rotation


def _omega(rot_prev, rot_next, rot_mid, dt):
    skew = (rot_next - rot_prev) / (2 * dt) @ rot_mid.T
    return np.array([skew[2, 1], skew[0, 2], skew[1, 0]])


@settings(max_examples=15, deadline=None)
@given(
    x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-np.pi, np.pi),
    v=st.floats(-1.5, 1.5), heading_rate=st.floats(-1, 1),
    vdot=st.floats(-3, 3), heading_accel=st.floats(-5, 5),
)
def test_accelerations_match_finite_differences(waves, wheel_offsets, x, y, heading, v,
                                                heading_rate, vdot, heading_accel):
    state = State(x, y, heading, v, heading_rate)
    motion = base_motion(waves, wheel_offsets, state)
    step = functools.partial(_integrate, waves, wheel_offsets)
    pose = functools.partial(_pose, waves, wheel_offsets)
    u = np.array([vdot, heading_accel])
    s0 = np.array([x, y, heading, v, heading_rate])
    dt = 1e-3
    s_next = step(s0, u, dt)
    s_prev = step(s0, u, -dt)
    (c_prev, r_prev), (c0, r0), (c_next, r_next) = pose(s_prev), pose(s0), pose(s_next)
    np.testing.assert_allclose(motion.com_velocity, (c_next - c_prev) / (2 * dt), atol=2e-6)
    np.testing.assert_allclose(motion.com_accel(u), (c_next - 2 * c0 + c_prev) / dt**2,
                               atol=2e-4)
    np.testing.assert_allclose(motion.angular_velocity, _omega(r_prev, r_next, r0, dt),
                               atol=2e-6)
    # angular acceleration: central difference of Omega at +-dt
    s_pp, s_mm = step(s0, u, 2 * dt), step(s0, u, -2 * dt)
    w_next = _omega(r0, pose(s_pp)[1], r_next, dt)
    w_prev = _omega(pose(s_mm)[1], r0, r_prev, dt)
    np.testing.assert_allclose(motion.angular_accel(u), (w_next - w_prev) / (2 * dt), atol=5e-4)


def test_plane_velocity_is_along_the_forward_axis(wheel_offsets):
    """On a plane the CoM velocity is exactly v times the chassis forward axis (eq. 34)."""
    terrain = Plane(np.radians(20), np.radians(40))
    state = State(1.0, -2.0, np.radians(75), v=1.3, heading_rate=0.4)
    motion = base_motion(terrain, wheel_offsets, state)
    np.testing.assert_allclose(motion.com_velocity, 1.3 * motion.rotation[:, 0], atol=1e-12)


def test_flat_ground_straight_line(wheel_offsets):
    """On flat ground: a = vdot * forward, no angular motion but the heading's."""
    motion = base_motion(Plane(0.0), wheel_offsets, State(0, 0, 0.3, v=2.0, heading_rate=0.5))
    u = np.array([1.5, 2.0])
    ch, sh = np.cos(0.3), np.sin(0.3)
    expected = 1.5 * np.array([ch, sh, 0]) + 2.0 * 0.5 * np.array([-sh, ch, 0])
    np.testing.assert_allclose(motion.com_accel(u), expected, atol=1e-12)
    np.testing.assert_allclose(motion.angular_velocity, [0, 0, 0.5], atol=1e-12)
    np.testing.assert_allclose(motion.angular_accel(u), [0, 0, 2.0], atol=1e-12)


def test_arm_controls_do_not_move_the_chassis(waves, wheel_offsets):
    state = State(0.5, 0.5, 0.2, v=1.0, arm_angles=[0.1, 0.2])
    motion = base_motion(waves, wheel_offsets, state)
    assert motion.n_controls == 4
    assert np.all(motion.com_accel_gain[:, 2:] == 0)
    assert np.all(motion.angular_accel_gain[:, 2:] == 0)


def test_bad_state_is_named():
    with pytest.raises(ValueError, match="heading must be finite"):
        State(0, 0, float("nan"))
