r"""``mm_fac.motion.evolution.integrate`` against closed forms: arcs and straight lines on planes.

On a plane the exact posture's pitch depends on the heading only, so the unicycle's horizontal
velocity ``f(t) = v(t) cos(pitch(heading(t))) (cos heading(t), sin heading(t))`` depends on the
time only. Classical Runge-Kutta then reduces to Simpson's rule (its two midpoint stages agree),
whose error on one step of length ``h`` is, per component, exactly

.. math:: \int_0^h f - \tfrac{h}{6}(f_0 + 4 f_{h/2} + f_h) = -\tfrac{h^5}{2880} f^{(4)}(\xi),

so ``|error| <= h^5 / 2880 * max |f''''|`` on the step, and ``n`` steps over a horizon ``T``
add up (no error propagation: ``f`` does not depend on the position) to at most
``T h^4 / 2880 * max |f''''|``. These are the tolerances asserted here, with the order of the
error checked by halving ``h``. A constant-acceleration straight line has ``f`` linear in ``t``,
which Simpson's rule integrates exactly; ``v``, ``heading``, ``heading_rate`` and the arm
follow in closed form by construction.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.motion.evolution import integrate
from mm_fac.motion.state import State
from mm_fac.world.terrain import Plane

ROUNDING = 1e-12  # [m] floating-point and exact-posture (Newton) slack on positions of ~10 m
INCLINE = (np.radians(20), np.radians(30))  # slope, uphill direction [rad]


def _arc(x0, y0, h0, v, w, t, slope=0.0, direction=0.0):
    """Closed form of the unicycle at constant ``v`` [m/s] and heading rate ``w`` [rad/s].

    Flat: ``x = x0 + (v/w)(sin(h0 + w t) - sin h0)``, ``y = y0 - (v/w)(cos(h0 + w t) - cos h0)``.
    On ``Plane(slope, direction)``, ``tan(pitch) = -k cos(phi)`` with ``k = tan(slope)`` and
    ``phi = heading - direction``; in the frame turned by ``direction`` the velocity is
    ``v (cos phi, sin phi) / sqrt(1 + k^2 cos^2 phi)``, which integrates to arcsin and arsinh.
    """
    k = np.tan(slope)
    p0, p1 = h0 - direction, h0 - direction + w * t
    if k == 0.0:
        along = v / w * (np.sin(p1) - np.sin(p0))
        across = -v / w * (np.cos(p1) - np.cos(p0))
    else:
        a = np.sqrt(1.0 + k * k)
        along = v / (w * k) * (np.arcsin(k * np.sin(p1) / a) - np.arcsin(k * np.sin(p0) / a))
        across = -v / (w * k) * (np.arcsinh(k * np.cos(p1)) - np.arcsinh(k * np.cos(p0)))
    c, s = np.cos(direction), np.sin(direction)
    return np.array([x0 + c * along - s * across, y0 + s * along + c * across])


def _velocity(heading, v, slope, direction):
    """Horizontal velocity [m/s] at ``heading`` on the plane, shape ``heading.shape + (2,)``."""
    phi = heading - direction
    speed = v / np.sqrt(1.0 + (np.tan(slope) * np.cos(phi)) ** 2)  # v cos(pitch)
    return speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1)


def _max_fourth_derivative(h0, v, w, t, slope, direction):
    """Per component ``max |f''''|`` [m/s^5] over the headings ``h0 .. h0 + w t``.

    ``f(t) = g(h0 + w t)``, so ``f'''' = w^4 g''''``; ``g''''`` by the central 4th difference
    (step 1e-2 rad: truncation ~1e-4, rounding ~1e-7 relative), with 1 % added for both.
    """
    step = 1e-2
    heading = np.linspace(h0, h0 + w * t, 201)
    g = [_velocity(heading + j * step, v, slope, direction) for j in (-2, -1, 0, 1, 2)]
    fourth = (g[0] - 4 * g[1] + 6 * g[2] - 4 * g[3] + g[4]) / step**4
    return 1.01 * w**4 * np.max(np.abs(fourth), axis=0)


def _run(terrain, wheel_offsets, state, control, dt, steps=1):
    for _ in range(steps):
        state = integrate(terrain, wheel_offsets, state, np.array([control]), dt)[0]
    return state


@pytest.mark.parametrize(("slope", "direction"), [(0.0, 0.0), INCLINE])
def test_one_step_of_an_arc_is_within_simpsons_error_and_fifth_order(wheel_offsets, slope,
                                                                     direction):
    terrain = Plane(slope, direction)
    x0, y0, h0, v, w = 0.3, -0.2, 0.4, 1.2, 0.8
    errors = []
    for dt in (0.4, 0.2, 0.1, 0.05):
        end = _run(terrain, wheel_offsets, State(x0, y0, h0, v, w), [0.0, 0.0], dt)
        error = np.abs([end.x, end.y] - _arc(x0, y0, h0, v, w, dt, slope, direction))
        bound = dt**5 / 2880 * _max_fourth_derivative(h0, v, w, dt, slope, direction)
        assert np.all(error <= bound + ROUNDING), (dt, error, bound)
        if slope == 0.0:  # flat: |f''''| <= v w^4 on both axes
            assert np.all(error <= v * w**4 * dt**5 / 2880 + ROUNDING)
        assert end.heading == pytest.approx(h0 + w * dt, abs=1e-15)
        assert end.heading_rate == w and end.v == v
        errors.append(np.hypot(*error))
    if slope == 0.0:
        # the leading term h^5 f''''/2880 has |f''''| = v w^4 on a circle: halving h divides
        # the error by 2^5 (measured 31.9 to 32.0)
        orders = np.log2(np.array(errors[:-1]) / errors[1:])
        np.testing.assert_allclose(orders, 5.0, atol=0.02)


@pytest.mark.parametrize(("slope", "direction"), [(0.0, 0.0), INCLINE])
def test_many_steps_of_an_arc_converge_at_fourth_order(wheel_offsets, slope, direction):
    """Over a fixed 1.6 s (a 74 deg turn), halving the step divides the error by 2^4."""
    terrain = Plane(slope, direction)
    x0, y0, h0, v, w, horizon = 0.3, -0.2, 0.4, 1.2, 0.8, 1.6
    exact = _arc(x0, y0, h0, v, w, horizon, slope, direction)
    fourth = _max_fourth_derivative(h0, v, w, horizon, slope, direction)
    errors = []
    for steps in (2, 4, 8, 16, 32):
        dt = horizon / steps
        end = _run(terrain, wheel_offsets, State(x0, y0, h0, v, w), [0.0, 0.0], dt, steps)
        error = np.abs([end.x, end.y] - exact)
        assert np.all(error <= horizon * dt**4 / 2880 * fourth + ROUNDING), (steps, error)
        assert end.heading == pytest.approx(h0 + w * horizon, abs=1e-14)
        errors.append(np.hypot(*error))
    orders = np.log2(np.array(errors[:-1]) / errors[1:])  # measured 4.00 to 4.03
    np.testing.assert_allclose(orders, 4.0, atol=0.05)


@pytest.mark.parametrize(("slope", "direction"), [(0.0, 0.0), INCLINE])
def test_constant_acceleration_straight_line_is_exact(wheel_offsets, slope, direction):
    """``x = x0 + (v0 t + a t^2 / 2) cos(pitch) (cos h, sin h)``: exact to rounding."""
    terrain = Plane(slope, direction)
    x0, y0, h, v0, a, t = 0.3, -0.2, 0.7, 0.5, 1.5, 2.0
    start = State(x0, y0, h, v0, 0.0, arm_angles=[0.2, -0.1], arm_rates=[0.3, 0.0])
    end = _run(terrain, wheel_offsets, start, [a, 0.0, 1.0, -2.0], t)
    cos_pitch = 1.0 / np.sqrt(1.0 + (np.tan(slope) * np.cos(h - direction)) ** 2)
    distance = cos_pitch * (v0 * t + 0.5 * a * t**2)  # 4 m along the chassis axis
    np.testing.assert_allclose([end.x, end.y], [x0 + distance * np.cos(h),
                                                y0 + distance * np.sin(h)], rtol=0, atol=1e-13)
    assert end.heading == h and end.heading_rate == 0.0
    assert end.v == pytest.approx(v0 + a * t, abs=1e-15)
    np.testing.assert_allclose(end.arm_angles, [0.2 + 0.3 * t + 0.5 * t**2, -0.1 - t**2],
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(end.arm_rates, [0.3 + 1.0 * t, -2.0 * t], rtol=0, atol=1e-15)


def test_heading_follows_the_heading_acceleration_exactly(wheel_offsets):
    start = State(0.0, 0.0, 0.1, 0.8, -0.4)
    end = _run(Plane(*INCLINE), wheel_offsets, start, [0.5, 1.5], 0.3)
    assert end.heading == pytest.approx(0.1 - 0.4 * 0.3 + 0.5 * 1.5 * 0.3**2, abs=1e-15)
    assert end.heading_rate == pytest.approx(-0.4 + 1.5 * 0.3, abs=1e-15)
    assert end.v == pytest.approx(0.8 + 0.5 * 0.3, abs=1e-15)


@settings(max_examples=30, deadline=None)
@given(x0=st.floats(-5, 5), y0=st.floats(-5, 5), h0=st.floats(-np.pi, np.pi),
       v=st.floats(-2, 2), w=st.floats(0.1, 2).flatmap(lambda m: st.sampled_from([m, -m])),
       dt=st.floats(0.02, 0.5),
       slope=st.one_of(st.just(0.0), st.floats(np.radians(2), np.radians(35))),
       direction=st.floats(-np.pi, np.pi))
def test_any_arc_step_is_within_simpsons_error(wheel_offsets, x0, y0, h0, v, w, dt, slope,
                                               direction):
    terrain = Plane(slope, direction)
    end = _run(terrain, wheel_offsets, State(x0, y0, h0, v, w), [0.0, 0.0], dt)
    error = np.abs([end.x, end.y] - _arc(x0, y0, h0, v, w, dt, slope, direction))
    bound = dt**5 / 2880 * _max_fourth_derivative(h0, v, w, dt, slope, direction)
    assert np.all(error <= bound + ROUNDING), (error, bound)
