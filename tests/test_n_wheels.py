r"""Bases of n >= 3 contacts: contact models, wrench cone and tip-over against hand results.

On a plane the exact posture of any chassis whose point contacts lie in one body plane
(``z = -h`` in B) is the same: the chassis plane parallel to the ground, ``h`` above it. So the
required wrench ``D(u)``, the chassis pose and the terrain normal of the paper's 4-wheel base
(:func:`stability_map`) serve any such layout, and the contact-level functions
(:func:`contact_frames`, :func:`contact_matrix`, :func:`solve_contact`, :func:`cone_facets`,
:func:`tipover_axes`) are checked here on layouts of 3, 4 and 6 contacts with hand-built frames.

**Closed-form normal forces at rest.** In the chassis frame on the plane (``e1`` forward, ``e2``
left, ``n`` the ground normal) contact ``i`` sits at ``r_i = a_i e1 + b_i e2 - h n`` from the
CoM and pushes with ``f_i = N_i n + tau_i``, ``tau_i`` in the plane. With ``D = (F, 0)`` the
wrench the contacts must apply at rest (``F = m g z``; ``F_1 = F . e1``, ``F_2 = F . e2``),
force balance along ``n`` and the moment balance about ``e1`` and ``e2`` (the tangential forces
enter those only through their sum, which force balance fixes at ``(F_1, F_2)``) read

.. math::

    \sum_i N_i = F . n, \quad \sum_i a_i N_i = -h F_1, \quad \sum_i b_i N_i = -h F_2 .

For a tripod these three equations fix the normals (the chassis is statically determinate in
them; Cramer's rule). For more contacts every distribution of ``A C = D`` satisfies them, and
the remaining equations involve ``T`` and ``L`` only: the minimum-norm distribution has the
minimum-norm normals of these three, ``N_i = mu_0 + mu_1 a_i + mu_2 b_i``. For a layout
symmetric about its centre (``sum x_j = sum y_j = sum x_j y_j = 0``, a rectangle of 4 or 6
wheels) with the CoM at ``(dx, dy)`` from that centre, ``a_i = x_i - dx``, ``b_i = y_i - dy`` and

.. math::

    N_i = \frac{F . n}{n} + x_i \frac{dx\, F . n - h F_1}{\sum_j x_j^2}
        + y_i \frac{dy\, F . n - h F_2}{\sum_j y_j^2},

on flat ground ``m g (1/n + dx x_i / sum x_j^2 + dy y_i / sum y_j^2)``. The paper's ``A`` has no
side force: its pseudo-inverse drops ``F_2`` (the part of ``D`` outside its range, see
mm_fac.conventions), so across a slope its normals are those with ``F_2 = 0``.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac import fac
from mm_fac.errors import InputError
from mm_fac.fac import AccelerationGrid
from mm_fac.motion.state import State
from mm_fac.physics import contact, tipover
from mm_fac.physics.contact import ContactModel
from mm_fac.physics.layout import carried_columns, carry_key
from mm_fac.physics.wrench_cone import cone_facets, cone_facets_enumerated
from mm_fac.robot.model import load_robot
from mm_fac.robot.wheels import Wheels
from mm_fac.stability.map import stability_map, stability_map_batch
from mm_fac.world.terrain import Plane, Sinusoid

BASE = load_robot("paper", with_arm=False, visuals=False)
HEIGHT = 0.6  # the contacts' depth below the CoM [m]
DIRECTION = 0.3  # the planes rise toward this horizontal direction [rad]
GRID = AccelerationGrid.base()
MODELS = ("paper", "lateral", "cwc")


def rectangle(n: int, half_length: float, half_width: float) -> np.ndarray:
    """``n`` (even) contacts on the sides of a rectangle, counter-clockwise from front-left."""
    xs = np.linspace(half_length, -half_length, n // 2)
    left = [(x, half_width, -HEIGHT) for x in xs]
    right = [(x, -half_width, -HEIGHT) for x in xs[::-1]]
    return np.array(left + right)


@lru_cache(maxsize=64)
def plane_state(slope: float, across: bool, v: float = 0.0, rate: float = 0.0):
    """The 4-wheel base's map on ``Plane(slope, DIRECTION)``, facing uphill or across it."""
    terrain = Plane(slope, DIRECTION)
    heading = DIRECTION + (np.pi / 2 if across else 0.0)
    return terrain, stability_map(BASE, terrain, State(0.0, 0.0, heading, v, rate), "lateral")


def contact_forces(wheels: Wheels, slope: float, across: bool, model: ContactModel,
                   v: float = 0.0, rate: float = 0.0) -> contact.ContactForces:
    """``solve_contact`` for ``wheels`` (contacts at ``z = -h`` in B) on the plane state."""
    terrain, smap = plane_state(slope, across, v, rate)
    rotation, com = smap.motion.rotation, smap.motion.com_position
    points = com + wheels.hubs @ rotation.T
    normals = terrain.normal(points[:, 0], points[:, 1])
    frames = contact.contact_frames(normals, points, com, rotation)
    matrix = contact.contact_matrix(frames, model.name, wheels.carries)
    return contact.solve_contact(matrix, smap.wrench, model, wheels)


def in_plane(slope: float, across: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(F_1, F_2, F . n)`` of the wrench at rest, and the chassis axes ``e1, e2, n`` (rows)."""
    terrain, smap = plane_state(slope, across)
    force = smap.wrench.offset[:3]
    axes = smap.motion.rotation.T  # rows e1, e2 and (to 1e-12) the ground normal
    return axes @ force, axes


slopes = st.floats(0.0, np.radians(20.0))
facing = st.booleans()


# ---------------------------------------------------------------------------- normal forces
@settings(max_examples=25, deadline=None)
@given(slopes, facing, st.floats(0.0, 2 * np.pi / 3),
       st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
       st.lists(st.floats(0.5, 0.9), min_size=3, max_size=3),
       st.sampled_from([("wheel",) * 3, ("caster", "wheel", "wheel"), ("wheel", "omni", "wheel"),
                        ("omni", "wheel", "omni")]), st.sampled_from(MODELS[1:]))
def test_tripod_normals_follow_from_moment_balance(slope, across, turn, shifts, radii, kinds,
                                                   name):
    """Three contacts around the CoM: the normals solve the 3 x 3 system (Cramer's rule).

    The contacts about 120 deg apart (each within 0.3 rad), so the CoM is inside the triangle.
    """
    angles = turn + 2 * np.pi / 3 * np.arange(3) + np.array(shifts)
    layout = np.column_stack([radii * np.cos(angles), radii * np.sin(angles),
                              np.full(3, -HEIGHT)])
    wheels = Wheels.points(layout, kinds=kinds)
    (f_1, f_2, f_n), _ = in_plane(slope, across)
    system = np.vstack([np.ones(3), layout[:, 0], layout[:, 1]])
    rhs = np.array([f_n, -HEIGHT * f_1, -HEIGHT * f_2])
    determinant = np.linalg.det(system)
    cramer = [np.linalg.det(np.where(np.arange(3) == i, rhs[:, None], system)) / determinant
              for i in range(3)]
    forces = contact_forces(wheels, slope, across, ContactModel(name))
    u = np.zeros(2)
    np.testing.assert_allclose(forces.normal(u), cramer, atol=1e-8)
    np.testing.assert_allclose(forces.matrix @ forces.forces(u), forces.wrench(u), atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(st.sampled_from([4, 6]), slopes, facing, st.floats(-0.1, 0.1), st.floats(-0.1, 0.1),
       st.floats(0.4, 0.8), st.floats(0.3, 0.7), st.sampled_from(MODELS))
def test_rectangle_normals_are_the_minimum_norm_load_transfer(n, slope, across, dx, dy,
                                                              half_length, half_width, name):
    """4 or 6 wheels on a rectangle, CoM at (dx, dy) from its centre: the closed form."""
    layout = rectangle(n, half_length, half_width)
    wheels = Wheels.points(layout - [dx, dy, 0.0])
    (f_1, f_2, f_n), _ = in_plane(slope, across)
    if name == "paper":
        f_2 = 0.0  # outside the range of the paper's A: dropped by its pseudo-inverse
    x, y = layout[:, 0], layout[:, 1]
    closed_form = (f_n / n + x * (dx * f_n - HEIGHT * f_1) / np.sum(x**2)
                   + y * (dy * f_n - HEIGHT * f_2) / np.sum(y**2))
    forces = contact_forces(wheels, slope, across, ContactModel(name))
    np.testing.assert_allclose(forces.minimum_norm(np.zeros(2))[n:2 * n], closed_form,
                               atol=1e-8)


def test_flat_ground_normals_are_m_g_over_n():
    for n in (4, 6):
        forces = contact_forces(Wheels.points(rectangle(n, 0.6, 0.5)), 0.0, False,
                                ContactModel("lateral"))
        np.testing.assert_allclose(forces.normal(np.zeros(2)), BASE.total_mass * 9.81 / n,
                                   atol=1e-9)


# ---------------------------------------------------------------------------- what is carried
MIXED = Wheels.points(rectangle(6, 0.6, 0.5), kinds=("wheel", "caster", "omni", "wheel",
                                                      "omni", "caster"))


@settings(max_examples=20, deadline=None)
@given(slopes, facing, st.floats(0.0, 1.0), st.floats(-0.5, 0.5), st.sampled_from(MODELS),
       st.floats(-3.0, 3.0), st.floats(-8.0, 8.0))
def test_force_balance_and_uncarried_forces_are_exactly_zero(slope, across, v, rate, name,
                                                              vdot, heading_accel):
    """``A C = D`` for every model (paper: facing uphill, not turning: no side force to apply);
    a caster's ``T`` and ``L`` and an omni wheel's ``L`` are exactly 0."""
    if name == "paper":
        across, rate = False, 0.0
    forces = contact_forces(MIXED, slope, across, ContactModel(name), v, rate)
    u = np.array([vdot, heading_accel])
    c = forces.forces(u)
    np.testing.assert_allclose(forces.matrix @ c, forces.wrench(u), atol=1e-8)
    caster, omni = np.array(MIXED.kinds) == "caster", np.array(MIXED.kinds) == "omni"
    assert np.all(forces.traction(u)[caster] == 0.0)
    assert np.all(forces.lateral(u)[caster | omni] == 0.0)


def test_rows_hold_only_what_each_contact_carries():
    n, carries = MIXED.n, MIXED.carries
    rows = contact.constraint_rows("lateral", 0.7, n, carries)
    names = contact.constraint_names("lateral", MIXED.names, "0", carries)
    per_wheel = {"wheel": 5, "omni": 3, "caster": 1}  # N >= 0 and the friction rows
    assert rows.shape == (sum(per_wheel[k] for k in MIXED.kinds), 3 * n) == (len(names), 18)
    assert names[:7] == ("wheel_1: N >= 0", "wheel_1: +T +L <= rho N", "wheel_1: +T -L <= rho N",
                         "wheel_1: -T +L <= rho N", "wheel_1: -T -L <= rho N",
                         "wheel_2: N >= 0", "wheel_3: N >= 0")
    assert names[7:9] == ("wheel_3: +T <= rho N", "wheel_3: -T <= rho N")
    assert np.all(np.count_nonzero(rows, axis=1) >= 1)  # no row reads 0 <= 0
    assert np.all(rows[:, ~carried_columns(carry_key(n, carries), lateral=True)] == 0.0)
    normal = contact.normal_rows(rows, n)
    assert [names[i] for i in np.flatnonzero(normal)] == [f"wheel_{i}: N >= 0"
                                                         for i in range(1, 7)]
    paper = contact.constraint_rows("paper", 0.7, n, carries)
    assert paper.shape == (6 + 2 * 4, 2 * n)  # the four traction carriers: +-T <= rho N
    with pytest.raises(InputError, match=r"\(6, 2\)"):
        contact.constraint_rows("lateral", 0.7, n, carries[:4])


# ---------------------------------------------------------------------------- FAC
@settings(max_examples=12, deadline=None)
@given(st.sampled_from([3, 6]), slopes, facing, st.floats(0.0, 1.0), st.floats(-0.5, 0.5))
def test_cwc_count_bounds_the_lateral_count(n, slope, across, v, rate):
    """Every lateral-stable control is cwc-stable, for three and six contacts."""
    layout = (rectangle(6, 0.6, 0.5) if n == 6 else
              np.array([(0.6, 0.0, -HEIGHT), (-0.5, 0.55, -HEIGHT), (-0.5, -0.55, -HEIGHT)]))
    wheels = Wheels.points(layout)
    cone = contact_forces(wheels, slope, across, ContactModel("cwc"), v, rate)
    lateral = contact_forces(wheels, slope, across, ContactModel("lateral"), v, rate)
    cone_mask = fac.feasible_mask_2d(cone.G, cone.h, GRID)
    lateral_mask = fac.feasible_mask_2d(lateral.G, lateral.h, GRID)
    for i, j in np.argwhere(lateral_mask & ~cone_mask):  # only on a facet (rounding)
        assert np.min(cone.constraints.margins(GRID.point((i, j)))) > -1e-9
    assert cone_mask.sum() >= lateral_mask.sum()


@pytest.mark.parametrize("name", MODELS)
def test_six_wheel_count_is_monotone_in_rho(name):
    wheels = Wheels.points(rectangle(6, 0.6, 0.5))
    counts = [fac.count(f.G, f.h, GRID) for f in (
        contact_forces(wheels, np.radians(10), True, ContactModel(name, rho), 0.8, 0.3)
        for rho in (0.0, 0.2, 0.4, 0.7, 1.0))]
    assert counts == sorted(counts) and counts[0] == 0 and counts[-1] > 0


def test_six_wheel_cone_facets_agree_with_enumeration():
    """qhull on a section and the enumeration of every 5 of the 24 edges (or fewer: a caster
    has one, an omni wheel two) find the same facets; a cone in a lower-dimensional span too."""
    for wheels in (Wheels.points(rectangle(6, 0.6, 0.5)), MIXED):
        forces = contact_forces(wheels, np.radians(12), True, ContactModel("cwc"), 0.5, 0.2)
        for rho in (0.0, 0.7):
            qhull = cone_facets(forces.matrix, rho, wheels.carries)
            enumerated = cone_facets_enumerated(forces.matrix, rho, wheels.carries)
            assert qhull.shape == enumerated.shape
            distance = np.abs(qhull[:, None, :] - enumerated[None, :, :]).max(axis=2)
            assert distance.min(axis=1).max() < 1e-7
    omni = Wheels.points(rectangle(4, 0.6, 0.5), kinds=("omni",) * 4)
    forces = contact_forces(omni, np.radians(10), False, ContactModel("cwc"))
    facets = cone_facets(forces.matrix, 0.7, omni.carries)
    _, axes = in_plane(np.radians(10), False)
    side = np.concatenate([axes[1], np.zeros(3)])  # no contact pushes along the axles
    assert np.max(facets @ side) > 0 and np.max(facets @ -side) > 0
    # the paper's T, N columns give each wheel the omni wheel's two edges: the same cone
    wheels = Wheels.points(rectangle(4, 0.6, 0.5))
    paper = contact_forces(wheels, np.radians(10), False, ContactModel("paper")).matrix
    same = cone_facets(paper, 0.7, wheels.carries)
    assert same.shape == facets.shape
    assert np.abs(same[:, None, :] - facets[None, :, :]).max(axis=2).min(axis=1).max() < 1e-9


# ---------------------------------------------------------------------------- tip-over
def test_tipover_runs_over_the_support_polygon():
    """A six-wheel rectangle tips over the four corner axes; an inner caster is no vertex."""
    six = Wheels.points(rectangle(6, 0.6, 0.5), names=("fl", "ml", "rl", "rr", "mr", "fr"))
    assert six.support_order().tolist() == [0, 2, 3, 5]
    with_caster = Wheels.points(np.vstack([rectangle(4, 0.6, 0.5), [(0.1, 0.0, -HEIGHT)]]),
                                kinds=("wheel",) * 4 + ("caster",))
    assert with_caster.support_order().tolist() == [0, 1, 2, 3]
    terrain, smap = plane_state(np.radians(10), True, 0.5, 0.3)
    rotation, com = smap.motion.rotation, smap.motion.com_position
    corners = com + rectangle(4, 0.6, 0.5) @ rotation.T
    points = com + six.hubs @ rotation.T
    geometry = tipover.tipover_axes(points[six.support_order()], com)
    reference = tipover.tipover_axes(corners, com)
    np.testing.assert_allclose(geometry.axes, reference.axes, atol=1e-15)
    np.testing.assert_allclose(geometry.levers, reference.levers, atol=1e-15)
    net = tipover.net_wrench_at_com(smap.wrench, com, com)
    rows_g, rows_h = tipover.tipover_constraints(geometry, net)
    assert rows_g.shape == (4, 2) and rows_h.shape == (4,)
    triangle = tipover.tipover_axes(points[[0, 3, 4]], com)
    assert tipover.tipover_angles(triangle, net.offset).shape == (3,)


# ---------------------------------------------------------------------------- 4 wheels, new path
PAPER_CORNERS = np.array([(0.6, 0.6, -0.6), (-0.6, 0.6, -0.6), (-0.6, -0.6, -0.6),
                          (0.6, -0.6, -0.6)])
OLD_COUNTS = [  # FAC of the 4-wheel code before n wheels (/work/main at cc94940), rho 0.7
    (Plane(np.radians(10)), State(0.0, 0.0, np.pi / 2), {"paper": 3240, "lateral": 2020,
                                                          "cwc": 7408}),
    (Sinusoid(0.3, 0.5, 0.3, 0.5), State(1, 2, 2.0, v=1.5, heading_rate=-0.5),
     {"paper": 3421, "lateral": 2577, "cwc": 6694}),
    (Sinusoid(0.7, 0.5, 0.7, 0.5), State(-5, -4, 0.5, v=1.0, heading_rate=0.3),
     {"paper": 2382, "lateral": 0, "cwc": 3024}),
]


def test_four_wheels_through_the_n_wheel_path_count_as_before():
    robot = dataclasses.replace(BASE, wheels=Wheels.points(PAPER_CORNERS,
                                                           kinds=("wheel",) * 4))
    for terrain, state, counts in OLD_COUNTS:
        for name, count in counts.items():
            smap = stability_map(robot, terrain, state, name)
            assert smap.fac() == count, (terrain, name)
            original = stability_map(BASE, terrain, state, name)
            np.testing.assert_array_equal(smap.G, original.G)
            np.testing.assert_array_equal(smap.h, original.h)
            np.testing.assert_array_equal(smap.tipover_G, original.tipover_G)
    assert smap.tipover.names[0] == "tip-over axis wheel_1-wheel_2"


def test_four_wheels_with_the_arm_count_as_before():
    arm = load_robot("paper")
    robot = dataclasses.replace(arm, wheels=Wheels.points(PAPER_CORNERS))
    state = State(-5, -4, 0.5, v=1.0, heading_rate=0.2, arm_angles=[0.3, 0.5],
                  arm_rates=[0.2, -0.1])
    grid = AccelerationGrid.with_arm(points=40)
    smap = stability_map(robot, Sinusoid(0.3, 0.5, 0.3, 0.5), state, "lateral")
    assert smap.fac(grid) == 330943


# ---------------------------------------------------------------------------- end to end
def test_stability_map_of_six_wheels_equals_the_contact_level_map():
    """``stability_map`` (and the batch) of a six-wheel base: the forces and rows above."""
    wheels = dataclasses.replace(MIXED, names=("fl", "ml", "rl", "rr", "mr", "fr"))
    robot = dataclasses.replace(BASE, wheels=wheels)
    terrain, _ = plane_state(np.radians(10), True, 0.5, 0.3)
    state = State(0.0, 0.0, DIRECTION + np.pi / 2, 0.5, 0.3)
    for name in MODELS:
        model = ContactModel(name)
        smap = stability_map(robot, terrain, state, model)
        (batch,) = stability_map_batch(robot, terrain, [state], model)
        level = contact_forces(wheels, np.radians(10), True, model, 0.5, 0.3)
        for found in (smap, batch):
            np.testing.assert_allclose(found.forces.matrix, level.matrix, atol=1e-9)
            np.testing.assert_allclose(found.forces.offset, level.offset, atol=1e-6)
            np.testing.assert_allclose(found.forces.gain, level.gain, atol=1e-6)
            assert found.tipover.names == ("tip-over axis fl-rl", "tip-over axis rl-rr",
                                           "tip-over axis rr-fr", "tip-over axis fr-fl")
            if name != "cwc":  # the facets' order is qhull's
                assert found.constraints.names == level.constraints.names
            assert found.fac() == fac.count(level.G, level.h, GRID)
