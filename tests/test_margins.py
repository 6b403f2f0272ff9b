"""Static and energy stability margins: closed forms on a box, an incline, a pendulum arm; the
SSM's sign against the force angle's; the margins of a map and the planner metrics."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.motion.state import State
from mm_fac.physics import margins, tipover
from mm_fac.stability.map import flat_ground_margin, stability_map
from mm_fac.trajectory import Trajectory
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Plane
from planners.algorithms.config import PlannerConfig
from planners.algorithms.greedy import plan
from planners.algorithms.metrics import METRICS, get_metric

G0 = 9.81
DOWN = np.array([0.0, 0.0, -1.0])


def box(a, b, alpha=0.0):
    """A 2a x 2b rectangle (CCW from above) on the plane z = x tan(alpha), and its frame."""
    ex = np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    ey = np.array([0.0, 1.0, 0.0])
    ez = np.array([-np.sin(alpha), 0.0, np.cos(alpha)])
    local = [(a, b), (-a, b), (-a, -b), (a, -b)]
    return np.array([u * ex + v * ey for u, v in local]), (ex, ey, ez)


@pytest.mark.parametrize(("a", "b", "cx", "cy", "h"),
                         [(0.6, 0.6, 0.0, 0.0, 0.7), (0.5, 0.3, 0.1, -0.05, 0.4),
                          (0.4, 0.8, -0.3, 0.2, 1.2)])
def test_box_on_horizontal_ground(a, b, cx, cy, h):
    points, _ = box(a, b)
    com = np.array([cx, cy, h])
    distances = [b - cy, a + cx, b + cy, a - cx]  # edges +y, -x, -y, +x
    assert margins.edge_distances(points, com) == pytest.approx(distances)
    assert margins.static_stability_margin(points, com) == pytest.approx(min(distances))
    rises = [np.hypot(d, h) - h for d in distances]
    assert margins.energy_heights(points, com) == pytest.approx(rises)
    assert margins.normalized_energy_stability_margin(points, com) == pytest.approx(min(rises))
    assert margins.tipping_energy(points, com, 11.5) == pytest.approx(11.5 * G0 * min(rises))
    assert margins.tipping_energies(points, com, 2.0) == pytest.approx(2.0 * G0 * np.array(rises))


def test_centred_square_nesm_is_hypotenuse_minus_height():
    points, _ = box(0.6, 0.6)
    d, h = 0.6, 0.7
    assert margins.normalized_energy_stability_margin(points, [0, 0, h]) == pytest.approx(
        np.sqrt(d**2 + h**2) - h)


@pytest.mark.parametrize("alpha_deg", [5, 20, 35])
def test_box_on_an_incline(alpha_deg):
    """The CoM at height h over the centre of a box on a slope of alpha, rising along x.

    Its vertical projection onto the plane is h tan(alpha) downhill of the centre: SSM =
    min(a - h tan(alpha), b). The downhill edge is horizontal: rise |R| - R_z with
    R = (a cos - h sin, 0, a sin + h cos); the side edges climb at psi = alpha:
    rise = cos(alpha) (sqrt(b^2 + h^2) - h).
    """
    alpha = np.radians(alpha_deg)
    a, b, h = 0.6, 0.5, 0.7
    points, (_, _, ez) = box(a, b, alpha)
    com = h * ez
    ssm = min(a - h * np.tan(alpha), b)
    assert margins.static_stability_margin(points, com) == pytest.approx(ssm)
    side = np.cos(alpha) * (np.hypot(b, h) - h)
    down = np.hypot(a, h) - (a * np.sin(alpha) + h * np.cos(alpha))
    up = np.hypot(a, h) - (-a * np.sin(alpha) + h * np.cos(alpha))
    assert margins.energy_heights(points, com) == pytest.approx([side, down, side, up])
    assert margins.normalized_energy_stability_margin(points, com) == pytest.approx(
        min(side, down))
    # beyond the angle where the CoM is over the downhill edge both margins turn negative
    steep, _ = box(a, b, np.arctan(a / h) + 0.05)
    ez_steep = np.array([-np.sin(np.arctan(a / h) + 0.05), 0, np.cos(np.arctan(a / h) + 0.05)])
    assert margins.static_stability_margin(steep, h * ez_steep) < 0
    assert margins.normalized_energy_stability_margin(steep, h * ez_steep) < 0


@pytest.mark.parametrize("phi_deg", [0, 15, 40, 70, -30])
def test_pendulum_arm_moves_the_margins_by_its_closed_form(phi_deg):
    """A point mass m on a massless arm of length L at angle phi from the vertical, pivot at
    height z0 above the base's CoM line: the whole CoM moves by mu L sin(phi) (mu = m / (M +
    m)) along x and sits at H = (M hb + m (z0 + L cos phi)) / (M + m)."""
    phi = np.radians(phi_deg)
    big_m, small_m, hb, z0, arm = 10.0, 2.0, 0.5, 0.8, 0.6
    a, b = 0.6, 0.9
    mu = small_m / (big_m + small_m)
    shift = mu * arm * np.sin(phi)
    height = (big_m * hb + small_m * (z0 + arm * np.cos(phi))) / (big_m + small_m)
    points, _ = box(a, b)
    com = np.array([shift, 0.0, height])
    d = a - abs(shift)
    assert margins.static_stability_margin(points, com) == pytest.approx(d)
    assert margins.normalized_energy_stability_margin(points, com) == pytest.approx(
        np.hypot(d, height) - height)
    assert margins.tipping_energy(points, com, big_m + small_m) == pytest.approx(
        (big_m + small_m) * G0 * (np.hypot(d, height) - height))


def test_ssm_along_a_net_force_shifts_by_the_acceleration():
    """Braking at ``a``: the net force (inertia forward) meets the ground h a / g ahead."""
    points, _ = box(0.6, 0.6)
    h, a = 0.7, 3.0
    force = np.array([a, 0.0, -G0])
    assert margins.projected_com(points, [0, 0, h], force) == pytest.approx([h * a / G0, 0, 0])
    assert margins.static_stability_margin(points, [0, 0, h], force) == pytest.approx(
        0.6 - h * a / G0)
    # NESM measured against -f: the field tilted by atan(a / g), as on an incline of that angle
    tilt = np.arctan(a / G0)
    expected = np.hypot(0.6, h) - (0.6 * np.sin(tilt) + h * np.cos(tilt))
    heights = margins.energy_heights(points, [0, 0, h], -force)
    assert heights[3] == pytest.approx(expected)  # the +x edge, the one it tips over


unit = st.floats(-1.0, 1.0)


@settings(max_examples=60)
@given(st.floats(0.0, 0.9), st.floats(-np.pi, np.pi), st.floats(0.1, 1.0), st.floats(0.1, 1.0),
       unit, unit, st.floats(0.2, 1.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_ssm_is_positive_iff_the_force_angle_is(tilt, azimuth, a, b, sx, sy, h, fx, fy):
    """Coplanar support, any tilt and CoM, gravity or a tilted net force: the signs agree."""
    normal = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                       np.cos(tilt)])
    ex = np.cross([0.0, 1.0, 0.0], normal)
    ex /= np.linalg.norm(ex)
    ey = np.cross(normal, ex)
    points = np.array([u * ex + v * ey for u, v in [(a, b), (-a, b), (-a, -b), (a, -b)]])
    com = 1.5 * (sx * a * ex + sy * b * ey) + h * normal
    force = 9.81 * np.array([fx, fy, -1.0])
    ssm = margins.static_stability_margin(points, com, force)
    geometry = tipover.tipover_axes(points, com)
    beta = tipover.tipover_margin(geometry, np.concatenate([force, np.zeros(3)]))
    if abs(ssm) > 1e-6:
        assert (ssm > 0) == (beta > 0)


@settings(max_examples=40)
@given(st.floats(0.0, 0.7), st.floats(-np.pi, np.pi), st.floats(0.2, 1.0), st.floats(0.2, 1.0),
       st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(0.2, 1.5))
def test_energy_heights_match_a_rotation_about_each_edge(tilt, azimuth, a, b, sx, sy, h):
    """The rise is the largest height gain of the CoM rotated about the edge, found by sweep."""
    normal = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth),
                       np.cos(tilt)])
    ex = np.cross([0.0, 1.0, 0.0], normal)
    ex /= np.linalg.norm(ex)
    ey = np.cross(normal, ex)
    points = np.array([u * ex + v * ey for u, v in [(a, b), (-a, b), (-a, -b), (a, -b)]])
    com = sx * a * ex + sy * b * ey + h * normal
    heights = margins.energy_heights(points, com)
    angles = np.linspace(-np.pi, np.pi, 20001)
    for i in range(4):
        p, axis = points[i], points[(i + 1) % 4] - points[i]
        axis /= np.linalg.norm(axis)
        r = com - p
        # Rodrigues: r cos t + (k x r) sin t + k (k . r)(1 - cos t); the z components
        z = (r[2] * np.cos(angles) + np.cross(axis, r)[2] * np.sin(angles)
             + axis[2] * (axis @ r) * (1 - np.cos(angles)))
        rise = z.max() - r[2]
        assert abs(heights[i]) == pytest.approx(rise, abs=1e-6)


# ----------------------------------------------------------------------------------------------
# a stability map's margins, the planner metrics


def test_map_margins_at_rest_on_flat_ground(arm_robot):
    smap = stability_map(arm_robot, Plane(0.0), State(0, 0, 0.4, arm_angles=arm_robot.arm_home))
    com = smap.tipover_geometry.com
    local = np.abs(np.array([[np.cos(0.4), np.sin(0.4)], [-np.sin(0.4), np.cos(0.4)]])
                   @ com[:2])  # the CoM in the chassis's horizontal axes
    half = 0.6  # the paper base's half-track and half-wheelbase
    d = half - local.max()
    height = com[2] - smap.support_points[0, 2]
    assert smap.ssm() == pytest.approx(d)
    assert smap.nesm() == pytest.approx(np.hypot(d, height) - height)
    assert smap.tipping_energy() == pytest.approx(arm_robot.total_mass * G0 * smap.nesm())
    assert smap.margin("ssm") == smap.ssm() and smap.margin("energy") == smap.tipping_energy()
    assert flat_ground_margin(arm_robot, "nesm") == pytest.approx(smap.nesm())


def test_map_ssm_under_braking_reaches_zero_where_the_force_angle_does(base_robot):
    """Braking at a: SSM = half-wheelbase - h a / g (the inertia force, through f_r)."""
    smap = stability_map(base_robot, Plane(0.0), State(0, 0, 0.0))
    com = smap.tipover_geometry.com
    height = com[2] - smap.support_points[0, 2]
    for decel in (0.0, 2.0, 6.0):
        assert smap.ssm([-decel, 0.0]) == pytest.approx(0.6 - com[0] - height * decel / G0)
    tipping = (0.6 - com[0]) * G0 / height
    for decel in (0.95 * tipping, 1.05 * tipping):
        assert (smap.ssm([-decel, 0]) > 0) == (smap.tipover_margin([-decel, 0]) > 0)


@pytest.mark.parametrize("slope_deg", [10, 25])
def test_map_margins_on_a_side_slope(base_robot, slope_deg):
    """Across the slope the side (now horizontal) edge is critical: closed form of the box."""
    alpha = np.radians(slope_deg)
    smap = stability_map(base_robot, Plane(alpha, np.pi / 2), State(0, 0, 0.0))
    com, points = smap.tipover_geometry.com, smap.support_points
    normal = margins.support_plane(points)[1]
    h = float((com - points.mean(axis=0)) @ normal)
    assert smap.ssm() == pytest.approx(0.6 - h * np.tan(alpha), abs=1e-9)
    assert smap.nesm() == pytest.approx(np.hypot(0.6, h) - (0.6 * np.sin(alpha)
                                                            + h * np.cos(alpha)), abs=1e-9)


def test_the_margin_metrics_are_registered():
    for name in ("ssm", "nesm", "energy"):
        assert name in METRICS and get_metric(name).margin == name
    assert PlannerConfig(metric="nesm").metric == "nesm"


@pytest.mark.parametrize(("terrain", "metric"), [("flat", "ssm"),
                                                 ("sinusoid:A=0.2,a=0.5,B=0.2,b=0.5", "ssm"),
                                                 ("sinusoid:A=0.2,a=0.5,B=0.2,b=0.5", "energy")])
def test_a_greedy_margin_plan_keeps_every_state_inside(base_robot, terrain, metric):
    ground = parse_terrain(terrain)
    config = PlannerConfig(planner="greedy", metric=metric, max_steps=6, candidates=12)
    tr = plan(base_robot, ground, State(-2, 0, 0.0), (2, 0), config)
    assert tr.n_steps >= 1
    for k in range(tr.n_states):
        smap = stability_map(base_robot, ground, tr.state(k), config.contact)
        assert smap.ssm() > 0 and smap.ssm(tr.controls[k]) > 0, k
        assert smap.nesm() > 0, k


def test_a_trajectory_records_each_states_margins_and_the_summary_their_least(base_robot):
    from planners.experiments.runs import summary

    ground = parse_terrain("sinusoid:A=0.2,a=0.5,B=0.2,b=0.5")
    config = PlannerConfig(planner="greedy", metric="nesm", max_steps=4, candidates=10)
    tr = plan(base_robot, ground, State(-2, 0, 0.0), (2, 0), config)
    maps = [stability_map(base_robot, ground, tr.state(k), config.contact)
            for k in range(tr.n_states)]
    for name, margin in (("ssm", "ssm"), ("nesm", "nesm"), ("tipping_energy", "energy")):
        np.testing.assert_allclose(getattr(tr, name),
                                   [m.margin(margin, tr.controls[k]) for k, m in enumerate(maps)],
                                   rtol=1e-12, atol=1e-12)
    n = tr.n_states - (1 if tr.fac[-1] == 0 and tr.n_states > 1 else 0)
    row = summary("nesm", tr)
    assert row["min_ssm"] == pytest.approx(min(m.ssm(tr.controls[k])
                                               for k, m in enumerate(maps[:n])))
    assert row["min_nesm"] == pytest.approx(min(m.nesm(tr.controls[k])
                                                for k, m in enumerate(maps[:n])))
    assert row["min_ssm"] > 0 and row["min_nesm"] > 0 and row["min_tipping_energy"] > 0
    # a last state without a stable control (FAC 0) is left out, as for the forces
    arrays = tr.arrays()
    arrays["fac"] = np.r_[tr.fac[:-1], 0]
    for name in ("ssm", "nesm", "tipping_energy"):
        arrays[name] = np.r_[getattr(tr, name)[:-1], -5.0]
    ended = Trajectory(**arrays, metadata=tr.metadata)
    cut = summary("nesm", ended)
    assert cut["min_ssm"] == pytest.approx(float(np.min(tr.ssm[:-1])))
    assert cut["min_tipping_energy"] == pytest.approx(float(np.min(tr.tipping_energy[:-1])))
    stable_end = {**arrays, "fac": np.r_[tr.fac[:-1], 7]}
    assert summary("nesm", Trajectory(**stable_end, metadata=tr.metadata)
                   )["min_nesm"] == -5.0  # the same last state with FAC > 0 counts
