"""Posture on planes (analytic), on the paper's sinusoid, derivatives and errors."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError, OutOfMapError
from mm_fac.motion import posture
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Plane

LEG = 0.6


def _plane_slopes(slope, direction, heading):
    gx, gy = np.tan(slope) * np.cos(direction), np.tan(slope) * np.sin(direction)
    k_f = gx * np.cos(heading) + gy * np.sin(heading)
    k_l = -gx * np.sin(heading) + gy * np.cos(heading)
    return k_f, k_l


def _plane_posture(terrain, slope, direction, x, y, heading):
    """Analytic posture on a plane: chassis bottom parallel to the plane (R e_z = n)."""
    k_f, k_l = _plane_slopes(slope, direction, heading)
    norm = np.sqrt(1 + k_f**2 + k_l**2)
    return (float(terrain.height(x, y)) + LEG / np.cos(slope), np.arcsin(k_l / norm),
            -np.arctan(k_f))


@settings(max_examples=60, deadline=None)
@given(slope=st.floats(0, np.radians(30)), direction=st.floats(-np.pi, np.pi),
       heading=st.floats(-np.pi, np.pi), x=st.floats(-10, 10), y=st.floats(-10, 10))
def test_exact_equals_analytic_on_planes(wheel_offsets, slope, direction, heading, x, y):
    terrain = Plane(slope, direction)
    result = posture.exact(terrain, wheel_offsets, x, y, heading)
    z, roll, pitch = _plane_posture(terrain, slope, direction, x, y, heading)
    assert abs(result.z - z) < 1e-9
    assert abs(result.roll - roll) < 1e-9
    assert abs(result.pitch - pitch) < 1e-9
    assert np.max(np.abs(result.gaps)) < 1e-9


def test_facing_uphill_signs(wheel_offsets):
    """Facing uphill the nose is up (pitch < 0); uphill to the left lifts the left (roll > 0)."""
    terrain = Plane(np.radians(15), 0.0)
    assert posture.exact(terrain, wheel_offsets, 0, 0, 0.0).pitch < 0
    side = posture.exact(terrain, wheel_offsets, 0, 0, -np.pi / 2)
    assert side.roll > 0 and abs(side.pitch) < 1e-12


@pytest.mark.parametrize("slope_deg", [10, 20, 30])
@pytest.mark.parametrize("heading_deg", [0, 45, 90])
def test_closed_form_error_is_the_linearisation(wheel_offsets, slope_deg, heading_deg):
    """Closed form = linearised angles (roll = k_l, pitch = -k_f) and z = g + l / cos^2."""
    slope, heading = np.radians(slope_deg), np.radians(heading_deg)
    terrain = Plane(slope, 0.0)
    result = posture.closed_form(terrain, wheel_offsets, 0.4, -0.3, heading)
    k_f, k_l = _plane_slopes(slope, 0.0, heading)
    g = float(terrain.height(0.4, -0.3))
    assert abs(result.z - (g + LEG / np.cos(slope) ** 2)) < 1e-12
    assert abs(result.roll - k_l) < 1e-12
    assert abs(result.pitch + k_f) < 1e-12
    z_exact = g + LEG / np.cos(slope)
    assert abs(result.z - z_exact) == pytest.approx(LEG * (1 / np.cos(slope) ** 2
                                                           - 1 / np.cos(slope)), rel=1e-9)


def test_closed_form_error_grows_with_slope(wheel_offsets):
    errors = []
    for slope_deg in (10, 20, 30):
        terrain = Plane(np.radians(slope_deg), 0.0)
        exact = posture.exact(terrain, wheel_offsets, 0, 0, 0.0)
        approx = posture.closed_form(terrain, wheel_offsets, 0, 0, 0.0)
        errors.append(abs(approx.pitch - exact.pitch))
    assert errors[0] < errors[1] < errors[2]


@pytest.mark.parametrize("heading_deg", [0, 30, 90])
def test_sinusoid_closed_form_agrees_with_exact(waves, wheel_offsets, heading_deg):
    """The paper's Fig. 3/9 claim on its terrain, along straight paths."""
    terrain = waves
    heading = np.radians(heading_deg)
    s = np.linspace(0, 8, 81)
    x, y = -4 + s * np.cos(heading), -4 + s * np.sin(heading)
    exact = posture.exact(terrain, wheel_offsets, x, y, heading)
    approx = posture.closed_form(terrain, wheel_offsets, x, y, heading)
    assert np.max(np.abs(exact.roll - approx.roll)) < np.radians(2)
    assert np.max(np.abs(exact.pitch - approx.pitch)) < np.radians(2)
    assert np.max(np.abs(exact.z - approx.z)) < 0.03
    # curved: the rigid chassis cannot touch with all four wheels, but nearly does
    assert 1e-6 < np.max(np.abs(exact.gaps)) < 0.05


def test_exact_minimises_the_squared_gaps(waves, wheel_offsets):
    terrain = waves
    best = posture.exact(terrain, wheel_offsets, 1.1, 0.4, 0.7)
    base = np.sum(best.gaps**2)
    rng = np.random.default_rng(0)
    for _ in range(20):
        dz, dr, dp = rng.normal(scale=1e-3, size=3)
        contacts = posture.contact_points(1.1, 0.4, best.z + dz, heading=0.7,
                                          roll=best.roll + dr, pitch=best.pitch + dp,
                                          wheel_offsets=wheel_offsets)
        gaps = contacts[:, 2] - terrain.height(contacts[:, 0], contacts[:, 1])
        assert np.sum(gaps**2) > base


def test_rotation_and_contacts_take_heading_roll_pitch_in_that_order(wheel_offsets):
    """Both take the angles by name, in the pose's order ``(heading, roll, pitch)``; positional
    angles are refused (an old ``(heading, pitch, roll)`` call would swap them silently)."""
    heading, roll, pitch = 0.4, 0.1, -0.25
    c, s = np.cos, np.sin
    rz = np.array([[c(heading), -s(heading), 0], [s(heading), c(heading), 0], [0, 0, 1]])
    ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    expected = rz @ ry @ rx
    with pytest.raises(TypeError):
        posture.rotation_matrix(heading, roll, pitch)  # type: ignore[misc]
    np.testing.assert_allclose(posture.rotation_matrix(heading=heading, roll=roll, pitch=pitch),
                               expected, atol=1e-15)
    contacts = posture.contact_points(1.0, 2.0, 3.0, heading=heading, roll=roll, pitch=pitch,
                                      wheel_offsets=wheel_offsets)
    np.testing.assert_allclose(contacts, [1.0, 2.0, 3.0] + wheel_offsets @ expected.T, atol=1e-15)
    level = posture.contact_points(0.0, 0.0, 0.0, heading=0.0, roll=roll, pitch=0.0,
                                   wheel_offsets=wheel_offsets)
    assert np.all(level[:2, 2] > level[2:, 2])  # roll > 0: left side (wheels 1, 2) up
    nose = posture.contact_points(0.0, 0.0, 0.0, heading=0.0, roll=0.0, pitch=0.2,
                                  wheel_offsets=wheel_offsets)
    assert nose[0, 2] < nose[1, 2]  # pitch > 0: nose down


def test_heading_reversal_symmetry(waves, wheel_offsets):
    """A symmetric chassis turned by pi: same z, opposite roll and pitch."""
    terrain = waves
    a = posture.exact(terrain, wheel_offsets, 0.7, -1.2, 0.3)
    b = posture.exact(terrain, wheel_offsets, 0.7, -1.2, 0.3 + np.pi)
    assert abs(a.z - b.z) < 1e-12
    assert abs(a.roll + b.roll) < 1e-12 and abs(a.pitch + b.pitch) < 1e-12


def test_vectorised_equals_scalar(waves, wheel_offsets):
    terrain = waves
    xs, ys, hs = np.array([0.1, 1.5, -2.0]), np.array([0.3, -0.7, 2.2]), np.array([0, 1, 2.5])
    many = posture.exact(terrain, wheel_offsets, xs, ys, hs)
    for i in range(3):
        one = posture.exact(terrain, wheel_offsets, xs[i], ys[i], hs[i])
        assert abs(many.z[i] - one.z) < 1e-12 and abs(many.roll[i] - one.roll) < 1e-12


def _finite_difference_check(wheel_offsets, terrain, p0, step=1e-5):
    d = posture.derivatives(terrain, wheel_offsets, *p0)

    def value(p):
        r = posture.exact(terrain, wheel_offsets, *p)
        return np.array([r.z, r.roll, r.pitch])

    def jac(p):
        return posture.derivatives(terrain, wheel_offsets, *p).jacobian

    jac_fd = np.zeros((3, 3))
    hess_fd = np.zeros((3, 3, 3))
    for a in range(3):
        dp = np.zeros(3)
        dp[a] = step
        jac_fd[:, a] = (value(p0 + dp) - value(p0 - dp)) / (2 * step)
        dp[a] = 1e-4
        hess_fd[:, :, a] = (jac(p0 + dp) - jac(p0 - dp)) / 2e-4
    np.testing.assert_allclose(d.jacobian, jac_fd, atol=1e-8)
    np.testing.assert_allclose(d.hessian, hess_fd, atol=1e-6)
    np.testing.assert_allclose(d.hessian, np.swapaxes(d.hessian, 1, 2), atol=1e-12)


@settings(max_examples=10, deadline=None)
@given(x=st.floats(-4, 4), y=st.floats(-4, 4), heading=st.floats(-np.pi, np.pi))
def test_derivatives_match_finite_differences_on_sinusoid(waves, wheel_offsets, x, y, heading):
    _finite_difference_check(wheel_offsets, waves, np.array([x, y, heading]))


def test_derivatives_match_finite_differences_on_a_map(wheel_offsets):
    xs, ys = np.linspace(0, 8, 41), np.linspace(0, 6, 31)
    heights = 0.4 * np.sin(0.6 * xs[None, :]) * np.cos(0.5 * ys[:, None]) + 0.05 * ys[:, None]
    terrain = ElevationMap(heights, (0.2, 0.2))
    _finite_difference_check(wheel_offsets, terrain, np.array([3.3, 2.9, 0.8]))


def test_plane_derivatives_are_analytic(wheel_offsets):
    """Facing ``heading`` on a plane: d pitch / d heading = d(-atan k_f)/d heading."""
    slope = np.radians(12)
    d = posture.derivatives(Plane(slope, 0.0), wheel_offsets, 0.0, 0.0, 0.4)
    k_f, k_l = _plane_slopes(slope, 0.0, 0.4)
    assert abs(d.jacobian[2, 2] + k_l / (1 + k_f**2)) < 1e-10  # dk_f/dh = k_l
    assert np.allclose(d.jacobian[:, :2], [[np.tan(slope), 0], [0, 0], [0, 0]], atol=1e-12)


def test_errors_name_the_input(wheel_offsets):
    terrain = ElevationMap(np.zeros((10, 10)), (1.0, 1.0))
    with pytest.raises(OutOfMapError, match=r"x=9\.4, y=4\.6\) m is outside the map"):
        posture.exact(terrain, wheel_offsets, 8.8, 4.0, 0.0)
    with pytest.raises(InputError, match="heading must be finite"):
        posture.exact(terrain, wheel_offsets, 4.0, 4.0, np.nan)
    with pytest.raises(InputError, match="wheel_offsets"):
        posture.exact(terrain, wheel_offsets[:2], 4.0, 4.0, 0.0)
    with pytest.raises(InputError, match="method"):
        posture.solve(terrain, wheel_offsets, 4.0, 4.0, 0.0, method="magic")
