"""Rim contacts (disk and sphere wheels) and any number of contacts in the posture solve."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from mm_fac.errors import InputError
from mm_fac.motion import posture
from mm_fac.robot.wheels import Wheels
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Plane

LEG = 0.6  # [m] the paper base's CoM height above level ground
RADIUS = 0.3  # [m]
CORNERS = np.array([[0.6, 0.6], [-0.6, 0.6], [-0.6, -0.6], [0.6, -0.6]])
TRIPOD = np.array([[0.7, 0.1, -LEG], [-0.5, 0.6, -LEG], [-0.4, -0.5, -LEG]])
HEXAPOD = np.column_stack([0.8 * np.cos(np.arange(6) * np.pi / 3 + 0.2),
                           0.5 * np.sin(np.arange(6) * np.pi / 3 + 0.2), np.full(6, -LEG)])


def _wheels(shapes, radius=RADIUS, lift=0.0):
    """The paper base on wheels of ``shapes``: hubs ``radius`` above its contacts (the left
    ones ``lift`` higher), axes along B's y."""
    radii = np.array([0.0 if s == "point" else radius for s in shapes])
    hubs = np.column_stack([CORNERS, radii - LEG])
    hubs[:2, 2] += lift
    return Wheels(("fl", "rl", "rr", "fr"), hubs, radii, np.tile([0.0, 1.0, 0.0], (4, 1)),
                  tuple(shapes), ("wheel",) * 4)


DISKS = _wheels(("disk",) * 4)
LAYOUTS = {"disk": DISKS, "sphere": _wheels(("sphere",) * 4),
           "mixed": _wheels(("disk", "sphere", "point", "disk"))}


def _analytic_plane_posture(terrain, x, y, heading):
    """Chassis parallel to the plane, the CoM ``LEG`` above it along its normal."""
    gx, gy = terrain.gradient(x, y)
    k_f = gx * np.cos(heading) + gy * np.sin(heading)
    k_l = -gx * np.sin(heading) + gy * np.cos(heading)
    return np.array([float(terrain.height(x, y)) + LEG * np.sqrt(1 + gx**2 + gy**2),
                     np.arcsin(k_l / np.sqrt(1 + k_f**2 + k_l**2)), -np.arctan(k_f)])


def _q(pose):
    return np.array([pose.z, pose.roll, pose.pitch])


def _hubs_and_axes(pose, wheels):
    rot = pose.rotation
    centre = np.array([pose.x, pose.y, pose.z])
    return centre + wheels.hubs @ rot.T, wheels.axes @ rot.T


poses = dict(slope=st.floats(0, np.radians(30)), direction=st.floats(-np.pi, np.pi),
             heading=st.floats(-np.pi, np.pi), x=st.floats(-5, 5), y=st.floats(-5, 5))


@settings(max_examples=40, deadline=None)
@given(layout=st.sampled_from(sorted(LAYOUTS)), lift=st.floats(-0.1, 0.1), **poses)
def test_on_a_plane_rims_touch_like_points_at_their_contacts(layout, lift, slope, direction,
                                                             heading, x, y):
    """Any base on a plane: the rim posture is the point posture at ``h - r d(R^T n)``.

    Lifting the left hubs rolls the chassis against the plane: the normal then leaves the
    disks' planes, and a mixed base's contacts are no longer coplanar in B (a sphere's
    follows the normal, a disk's stays at its rim's bottom), so it cannot touch everywhere.
    """
    terrain = Plane(slope, direction)
    wheels = _wheels(LAYOUTS[layout].shapes, lift=lift)
    rim = posture.exact(terrain, wheels, x, y, heading)
    normal_body = rim.rotation.T @ terrain.normal(x, y)
    offsets = wheels.contact_points(np.tile(normal_body, (4, 1)))
    point = posture.exact(terrain, offsets, x, y, heading)
    np.testing.assert_allclose(_q(rim), _q(point), atol=1e-9)
    np.testing.assert_allclose(rim.contacts, point.contacts, atol=1e-9)
    np.testing.assert_allclose(rim.gaps, point.gaps, atol=1e-9)
    if layout != "mixed" or lift == 0:
        assert np.max(np.abs(rim.gaps)) < 1e-9
    hubs, _ = _hubs_and_axes(rim, wheels)
    sphere = np.array([s == "sphere" for s in wheels.shapes])
    np.testing.assert_allclose(rim.contacts[sphere],
                               hubs[sphere] - RADIUS * terrain.normal(x, y), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(**poses)
def test_on_a_plane_disks_touch_at_hub_minus_r_n_and_the_posture_is_analytic(
        slope, direction, heading, x, y):
    """Hubs level in B, axes across: the chassis lies parallel to the plane, so the normal is
    in every wheel's plane and each contact is ``h - r n``."""
    terrain = Plane(slope, direction)
    rim = posture.exact(terrain, DISKS, x, y, heading)
    np.testing.assert_allclose(_q(rim), _analytic_plane_posture(terrain, x, y, heading),
                               atol=1e-9)
    hubs, _ = _hubs_and_axes(rim, DISKS)
    np.testing.assert_allclose(rim.contacts, hubs - RADIUS * terrain.normal(x, y), atol=1e-12)


@pytest.mark.parametrize("slope_deg", [5.0, 15.0, 30.0])
@pytest.mark.parametrize("across", [True, False])
def test_the_contact_moves_around_the_rim_on_a_slope(slope_deg, across):
    """Across the axle (a side slope, uphill to the left) or along it: the contact sits
    ``r sin(slope)`` uphill of the hub."""
    slope = np.radians(slope_deg)
    terrain = Plane(slope, np.pi / 2 if across else 0.0)  # uphill towards +y or +x
    rim = posture.exact(terrain, DISKS, 0.3, -0.2, 0.0)
    hubs, _ = _hubs_and_axes(rim, DISKS)
    shift = rim.contacts[:, :2] - hubs[:, :2]
    uphill = np.array([0.0, 1.0]) if across else np.array([1.0, 0.0])
    np.testing.assert_allclose(shift, np.tile(RADIUS * np.sin(slope) * uphill, (4, 1)),
                               atol=1e-12)
    assert abs(rim.roll - (slope if across else 0.0)) < 1e-12
    assert abs(rim.pitch - (0.0 if across else -slope)) < 1e-12


def _least_gap_on_the_rim(terrain, hub, axis):
    """The rim point of least vertical gap, independently of the fixed point: a root of the
    gap's derivative in the rim angle (brentq), the angle measured from the rim's bottom."""
    down = np.array([0.0, 0.0, -1.0]) + axis[2] * axis
    down /= np.linalg.norm(down)
    side = np.cross(axis, down)

    def point(t):
        return hub + RADIUS * (np.cos(t) * down + np.sin(t) * side)

    def gap_rate(t):
        gx, gy = terrain.gradient(*point(t)[:2])
        return np.array([-gx, -gy, 1.0]) @ (RADIUS * (-np.sin(t) * down + np.cos(t) * side))

    best = brentq(gap_rate, -0.6, 0.6, xtol=1e-15)
    around = np.linspace(-np.pi, np.pi, 361)
    gaps = [point(t)[2] - terrain.height(*point(t)[:2]) for t in np.append(around, best)]
    assert np.argmin(gaps) == len(around)  # the least gap of the whole rim
    return point(best)


@settings(max_examples=15, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), heading=st.floats(-np.pi, np.pi))
def test_on_a_sinusoid_the_contact_is_the_rim_point_whose_tangent_meets_the_ground(
        waves, x, y, heading):
    rim = posture.exact(waves, DISKS, x, y, heading)
    hubs, axes = _hubs_and_axes(rim, DISKS)
    spokes = rim.contacts - hubs
    normals = waves.normal(rim.contacts[:, 0], rim.contacts[:, 1])
    np.testing.assert_allclose(np.linalg.norm(spokes, axis=1), RADIUS, atol=1e-12)
    np.testing.assert_allclose(np.sum(spokes * axes, axis=1), 0.0, atol=1e-12)
    tangents = np.cross(axes, spokes)
    np.testing.assert_allclose(np.sum(tangents * normals, axis=1), 0.0, atol=1e-12)
    assert np.all(np.sum(spokes * normals, axis=1) < 0)  # below the hub
    for i in range(4):
        np.testing.assert_allclose(rim.contacts[i],
                                   _least_gap_on_the_rim(waves, hubs[i], axes[i]), atol=1e-10)


def _check_derivatives(terrain, wheels, p0, jacobian_tol=1e-7, hessian_tol=1e-6):
    """Jacobian and hessian against central differences of the exact posture."""
    d = posture.derivatives(terrain, wheels, *p0)
    jac_fd, hess_fd = np.zeros((3, 3)), np.zeros((3, 3, 3))
    for a in range(3):
        dp = np.zeros(3)
        dp[a] = 1e-5
        jac_fd[:, a] = (_q(posture.exact(terrain, wheels, *(p0 + dp)))
                        - _q(posture.exact(terrain, wheels, *(p0 - dp)))) / 2e-5
        dp[a] = 1e-4
        hess_fd[:, :, a] = (posture.derivatives(terrain, wheels, *(p0 + dp)).jacobian
                            - posture.derivatives(terrain, wheels, *(p0 - dp)).jacobian) / 2e-4
    np.testing.assert_allclose(d.jacobian, jac_fd, atol=jacobian_tol)
    np.testing.assert_allclose(d.hessian, hess_fd, atol=hessian_tol)
    np.testing.assert_allclose(d.hessian, np.swapaxes(d.hessian, 1, 2), atol=1e-12)


@settings(max_examples=4, deadline=None)
@given(x=st.floats(-4, 4), y=st.floats(-4, 4), heading=st.floats(-np.pi, np.pi))
def test_disk_derivatives_match_finite_differences_on_a_sinusoid(waves, x, y, heading):
    _check_derivatives(waves, DISKS, np.array([x, y, heading]))


def test_disk_derivatives_match_finite_differences_on_a_map():
    xs, ys = np.linspace(0, 8, 41), np.linspace(0, 6, 31)
    heights = 0.4 * np.sin(0.6 * xs[None, :]) * np.cos(0.5 * ys[:, None]) + 0.05 * ys[:, None]
    _check_derivatives(ElevationMap(heights, (0.2, 0.2)), DISKS, np.array([3.3, 2.9, 0.8]))


@settings(max_examples=30, deadline=None)
@given(legs=st.sampled_from([TRIPOD, HEXAPOD]), **poses)
def test_tripods_and_hexapods_stand_analytically_on_planes(legs, slope, direction, heading, x,
                                                           y):
    terrain = Plane(slope, direction)
    pose = posture.exact(terrain, legs, x, y, heading)
    np.testing.assert_allclose(_q(pose), _analytic_plane_posture(terrain, x, y, heading),
                               atol=1e-9)
    assert pose.contacts.shape == (len(legs), 3) and pose.gaps.shape == (len(legs),)
    assert np.max(np.abs(pose.gaps)) < 1e-9


@pytest.mark.parametrize("legs", [TRIPOD, HEXAPOD], ids=["n=3", "n=6"])
def test_any_number_of_contacts_on_a_sinusoid(waves, legs):
    """Batched shapes ``S + (n, 3)``, the derivatives, and a tripod's exact touch (three
    contacts for three unknowns)."""
    xs, ys, hs = np.array([[0.1, 1.5], [-2.0, 0.4]]), np.array([[0.3, -0.7], [2.2, 1.0]]), 0.7
    pose = posture.exact(waves, legs, xs, ys, hs)
    assert pose.contacts.shape == (2, 2, len(legs), 3) and pose.gaps.shape == (2, 2, len(legs))
    closed = posture.closed_form(waves, legs, xs, ys, hs)
    assert closed.contacts.shape == pose.contacts.shape
    assert (np.max(np.abs(pose.gaps)) < 1e-12) == (len(legs) == 3)
    _check_derivatives(waves, legs, np.array([0.4, -1.1, 2.0]))


def test_rim_contacts_need_the_terrain():
    with pytest.raises(InputError, match="pass the terrain"):
        posture.contact_points(0.0, 0.0, 0.6, heading=0.0, roll=0.0, pitch=0.0,
                               wheel_offsets=DISKS)
    level = posture.contact_points(0.0, 0.0, LEG, heading=0.0, roll=0.0, pitch=0.0,
                                   wheel_offsets=DISKS, terrain=Plane(0.0))
    np.testing.assert_allclose(level, DISKS.rest_contacts + [0.0, 0.0, LEG], atol=1e-15)
