r"""The ``compliant`` contact model against closed forms: a rigid chassis on a spring per contact.

Contact ``i`` is a spring ``K_i = diag(k_t, k_n, k_l)`` [N/m] along its traction, normal and side
direction; a small chassis displacement ``delta = (d, theta)`` (translation, rotation) stretches
it by ``d + theta x r_i`` projected on those directions, so ``C = K A^T delta`` and
``A C = D`` fix ``delta``. On flat ground with the four contacts at ``(+-a, +-b, -h)`` from the
CoM (the paper's base: ``a = b = h = 0.6`` m):

- **forward acceleration** ``vdot`` (``D = (m vdot, 0, m g, 0, 0, 0)`` about the CoM; no pitch
  acceleration): ``d_x`` and the pitch ``theta_y`` stretch every traction spring by
  ``d_x - h theta_y``, so ``T_i = m vdot k_t,i / sum_j k_t,j``. The normals
  ``N_i = k_n,i (d_z - x_i theta_y)``: with left-right symmetric stiffness the loads are those
  of two axles, statically determinate (two equations, force and pitch moment, two loads):
  each front wheel ``m g / 4 - m vdot h / (2 * 2a)``, each rear one ``+``; the same as the
  minimum-norm distribution (the warp mode, the only indeterminate one, is not excited).
- **yaw acceleration** (moment ``M_z = I_zz heading_accel``): the yaw ``theta_z`` stretches the
  traction springs by ``-y_i theta_z`` and the side springs by ``x_i theta_z``, so
  ``M_z = theta_z (k_t sum y_i^2 + k_l sum x_i^2)``,
  ``T_i = -y_i M_z k_t / (k_t sum y^2 + k_l sum x^2)``,
  ``L_i = x_i M_z k_l / (k_t sum y^2 + k_l sum x^2)``: the side forces carry the share
  ``k_l sum x^2 / (k_t sum y^2 + k_l sum x^2)`` of the moment.
- **across a side slope at rest**: the side load ``m g sin(theta)`` is shared by the side
  springs in proportion to ``k_l,i`` (every contact at the same depth: the roll moment reads
  only the sum); the normals are statically determinate, the lateral model's.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac import fac
from mm_fac.fac import AccelerationGrid
from mm_fac.motion.state import State
from mm_fac.physics import contact
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.wheels import Wheels
from mm_fac.stability.map import stability_map, state_fac
from mm_fac.world.terrain import Plane

G0 = 9.81
MASS = 10.0  # [kg] the paper base (test_contact.test_geometry_read_from_urdf)
RHO = 0.7  # the default friction
HALF = 0.6  # [m] half wheelbase = half track = CoM height above the contacts
FRONT_REAR = np.array([1, -1, -1, 1])  # x_i / a: front-left, rear-left, rear-right, front-right
LEFT_RIGHT = np.array([1, 1, -1, -1])  # y_i / b

base_states = st.builds(
    State, x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-np.pi, np.pi),
    v=st.floats(-2, 2), heading_rate=st.floats(-1, 1))


def springs(robot, traction=None, normal=None, lateral=None):
    """``robot`` with per-wheel stiffness [N/m] (each a number or (4,); default the robot's)."""
    k = np.array(robot.wheels.stiffness)
    for column, value in enumerate((traction, normal, lateral)):
        if value is not None:
            k[:, column] = value
    return dataclasses.replace(robot, wheels=robot.wheels.with_stiffness(k))


def test_defaults_from_the_mass():
    """k_n = m g / (n 1 cm), k_l = k_n / 2, k_t = k_n where traction is carried, else 0."""
    from mm_fac.robot.wheels import default_stiffness

    k = default_stiffness(("wheel", "omni", "caster"), mass=3.0)
    normal = 3.0 * G0 / (3 * 0.01)
    np.testing.assert_allclose(k, [[normal, normal, normal / 2], [normal, normal, 0],
                                   [0, normal, 0]], rtol=1e-15)


def test_the_paper_robot_gets_its_default_stiffness(base_robot, arm_robot):
    """urdf/paper.toml: ``static_sag = 0.1`` m (its suspension), the rest the defaults."""
    np.testing.assert_allclose(base_robot.wheels.stiffness,
                               np.tile([1.0, 1.0, 0.5], (4, 1)) * MASS * G0 / (4 * 0.1))
    total = arm_robot.total_mass  # 11.5 kg with the arm
    assert arm_robot.wheels.stiffness[0, 1] == pytest.approx(total * G0 / 0.4, rel=1e-12)


PLANE = Plane(np.radians(12.0), np.radians(30.0))


@settings(max_examples=20, deadline=None)
@given(state=base_states, scale=st.floats(1e-3, 1e6), smooth=st.booleans(),
       u=st.lists(st.floats(-3, 3), min_size=2, max_size=2))
def test_equal_isotropic_springs_are_the_lateral_model_where_the_ground_does_not_twist(
        base_robot, state, scale, smooth, u):
    """K = c I on a plane (every contact touches: no preload): C = A^+ D, the lateral model's,
    to 1e-9, for any c; and what lateral holds, compliant holds (its friction may share the
    traction the lateral pyramids refuse), within what cwc holds (any normals)."""
    inverse = "smooth" if smooth else "truncated"
    robot = springs(base_robot, scale, scale, scale)
    compliant = stability_map(robot, PLANE, state, ContactModel("compliant", inverse=inverse))
    lateral = stability_map(robot, PLANE, state, ContactModel("lateral", inverse=inverse))
    cwc = stability_map(robot, PLANE, state, ContactModel("cwc", inverse=inverse))
    size = 1.0 + np.abs(lateral.forces.forces(u)).max()
    np.testing.assert_allclose(compliant.forces.minimum_norm(u), lateral.forces.forces(u),
                               rtol=0, atol=1e-9 * size)
    grid = AccelerationGrid.base(points=30)
    assert lateral.fac(grid) <= compliant.fac(grid) <= cwc.fac(grid)


@settings(max_examples=10, deadline=None)
@given(state=base_states, scale=st.floats(1e-2, 1e2))
def test_the_twist_preload_scales_with_the_stiffness_and_applies_no_wrench(
        base_robot, waves, state, scale):
    """Where the ground twists under four contacts, their springs are pressed in by the
    posture's gaps: forces ``c K gap``-sized that the chassis cannot relieve. They scale with
    the stiffness, apply no net wrench (A C = D still), and vanish on a plane."""
    stiffer = dataclasses.replace(base_robot, wheels=base_robot.wheels.with_stiffness(
        scale * np.asarray(base_robot.wheels.stiffness)))
    u = np.array([1.0, -2.0])
    a = stability_map(base_robot, waves, state, "compliant")
    b = stability_map(stiffer, waves, state, "compliant")
    for smap in (a, b):
        d = smap.forces.wrench(u)
        assert np.linalg.norm(smap.forces.matrix @ smap.forces.minimum_norm(u) - d) < 1e-9 * (
            1 + np.abs(d).max())
    # the preload part: the difference from the unpressed distribution, linear in c
    unpressed = contact.solve_contact(a.forces.matrix, a.forces.wrench,
                                      ContactModel("compliant"), base_robot.wheels).minimum_norm(u)
    unpressed_b = contact.solve_contact(b.forces.matrix, b.forces.wrench,
                                        ContactModel("compliant"), stiffer.wheels).minimum_norm(u)
    twist_a = a.forces.minimum_norm(u) - unpressed
    twist_b = b.forces.minimum_norm(u) - unpressed_b
    np.testing.assert_allclose(unpressed_b, unpressed, rtol=0,
                               atol=1e-9 * (1 + np.abs(unpressed).max()))
    np.testing.assert_allclose(twist_b, scale * twist_a, rtol=0,
                               atol=1e-9 * (1 + np.abs(twist_b).max()))
    assert np.abs(a.forces.matrix @ twist_a).max() < 1e-9 * (1 + np.abs(twist_a).max())
    flat = stability_map(base_robot, PLANE, state, "compliant").forces
    flat_unpressed = contact.solve_contact(flat.matrix, flat.wrench, ContactModel("compliant"),
                                           base_robot.wheels).minimum_norm(u)
    np.testing.assert_allclose(flat.minimum_norm(u), flat_unpressed, rtol=0,
                               atol=1e-9 * (1 + np.abs(flat_unpressed).max()))


@pytest.mark.parametrize(("normal", "loads"), [
    (None, [1, 1, 1, 1]),
    ([1.0, 3.0, 3.0, 1.0], [1, 1, 1, 1]),  # front and rear axle differ: determinate, m g / 4
    ([2.0, 1.0, 2.0, 1.0], [4 / 3, 2 / 3, 4 / 3, 2 / 3]),  # a stiff diagonal: the warp mode
])
def test_rest_on_flat_ground(base_robot, normal, loads):
    """At rest N_i = k_n,i (d_z - theta_y x_i + theta_x y_i), T = L = 0.

    Equal springs, or springs symmetric left to right: m g / 4 (two axles, determinate). A
    stiff diagonal (``k = (2, 1, 2, 1)``) loads it: ``N_i = m g k_i / sum k`` with no rotation,
    which balances the moments (``sum x_i k_i = sum y_i k_i = 0``), the warp the rigid-body
    equations leave open and the minimum-norm distribution sets to 0.
    """
    robot = base_robot if normal is None else springs(base_robot, normal=normal)
    forces = stability_map(robot, Plane(0.0), State(0, 0, 0.4), "compliant").forces
    u = np.zeros(2)
    np.testing.assert_allclose(forces.minimum_norm(u)[4:8], MASS * G0 / 4 * np.array(loads),
                               atol=1e-10)
    np.testing.assert_allclose(forces.minimum_norm(u)[:4], 0, atol=1e-10)
    np.testing.assert_allclose(forces.minimum_norm(u)[8:], 0, atol=1e-10)
    assert forces.residual(u) < 1e-10


@pytest.mark.parametrize("vdot", [-3.0, 2.5])
@pytest.mark.parametrize(("traction", "normal"), [(None, None),
                                                  ([1.0, 3.0, 3.0, 1.0], [2.0, 1.0, 1.0, 2.0]),
                                                  ([0.0, 1.0, 1.0, 0.0], None)])
def test_flat_ground_load_transfer(base_robot, vdot, traction, normal):
    """T_i = m vdot k_t,i / sum k_t; each front wheel loses m vdot h / (2 * wheelbase)."""
    robot = springs(base_robot, traction=traction, normal=normal)
    forces = stability_map(robot, Plane(0.0), State(0, 0, 0.0), "compliant").forces
    u = np.array([vdot, 0.0])
    transfer = MASS * vdot * HALF / (2 * 2 * HALF)
    np.testing.assert_allclose(forces.minimum_norm(u)[4:8], MASS * G0 / 4 - transfer * FRONT_REAR,
                               atol=1e-9)
    k_t = robot.wheels.stiffness[:, 0]
    np.testing.assert_allclose(forces.minimum_norm(u)[:4], MASS * vdot * k_t / k_t.sum(), atol=1e-9)
    np.testing.assert_allclose(forces.minimum_norm(u)[8:], 0, atol=1e-9)
    d = forces.wrench(u)
    np.testing.assert_allclose(forces.matrix @ forces.minimum_norm(u), d, atol=1e-9)


@pytest.mark.parametrize("ratio", [0.1, 0.5, 1.0, 4.0])
def test_yaw_moment_shared_by_traction_and_side_springs(base_robot, ratio):
    """k_l / k_t = ratio: the side forces carry ratio / (1 + ratio) of I_zz heading_accel."""
    robot = springs(base_robot, traction=1.0, lateral=ratio)
    forces = stability_map(robot, Plane(0.0), State(0, 0, 0.0), "compliant").forces
    u = np.array([0.0, 3.0])
    moment = base_robot.base_inertia[2, 2] * 3.0
    sum_squares = 4 * HALF**2  # sum x_i^2 = sum y_i^2
    traction = -HALF * LEFT_RIGHT * moment / (sum_squares * (1 + ratio))
    lateral = HALF * FRONT_REAR * moment * ratio / (sum_squares * (1 + ratio))
    np.testing.assert_allclose(forces.minimum_norm(u)[:4], traction, atol=1e-10)
    np.testing.assert_allclose(forces.minimum_norm(u)[8:], lateral, atol=1e-10)
    np.testing.assert_allclose(forces.minimum_norm(u)[4:8], MASS * G0 / 4, atol=1e-10)
    x, y = HALF * FRONT_REAR, HALF * LEFT_RIGHT  # the totals: no net force, the moment M_z
    assert forces.minimum_norm(u)[:4].sum() == pytest.approx(0, abs=1e-10)
    assert forces.minimum_norm(u)[8:].sum() == pytest.approx(0, abs=1e-10)
    spring_forces = forces.minimum_norm(u)
    assert (x * spring_forces[8:] - y * spring_forces[:4]).sum() == pytest.approx(moment, rel=1e-10)


@pytest.mark.parametrize("lateral", [[1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 3.0, 3.0],
                                     [4.0, 1.0, 1.0, 4.0], [0.2, 0.0, 1.0, 1.0]])
def test_side_slope_shares_the_side_load_by_lateral_stiffness(base_robot, lateral):
    """Across a slope at rest: the side springs share ``F = m g sin(theta)``; totals, normals fixed.

    In the plane the side and yaw displacement ``d_y, theta_z`` stretch the side springs by
    ``d_y + x_i theta_z`` and the traction springs (all ``k_t``) by ``-y_i theta_z``:
    ``sum L = F`` and no yaw moment give ``d_y sum k_l + theta_z sum x k_l = F``,
    ``d_y sum x k_l + theta_z (sum x^2 k_l + k_t sum y^2) = 0``. Side stiffness balanced front
    to rear (``sum x k_l = 0``): ``theta_z = 0``, ``L_i = F k_l,i / sum k_l``, ``T = 0``.
    """
    theta = np.radians(12.0)
    robot = springs(base_robot, traction=1.0, lateral=lateral)
    forces = stability_map(robot, Plane(theta, np.pi / 2), State(0, 0, 0.0), "compliant").forces
    u = np.zeros(2)
    k_l, x, y = np.array(lateral), HALF * FRONT_REAR, HALF * LEFT_RIGHT
    side = MASS * G0 * np.sin(theta)
    d_y, theta_z = np.linalg.solve([[k_l.sum(), (x * k_l).sum()],
                                    [(x * k_l).sum(), (x * x * k_l).sum() + (y * y).sum()]],
                                   [side, 0.0])
    np.testing.assert_allclose(forces.lateral(u), k_l * (d_y + x * theta_z), atol=1e-9)
    np.testing.assert_allclose(forces.traction(u), -y * theta_z, atol=1e-9)
    if (x * k_l).sum() == 0:
        np.testing.assert_allclose(forces.lateral(u), side * k_l / k_l.sum(), atol=1e-9)
    assert forces.lateral(u).sum() == pytest.approx(side, rel=1e-10)
    assert forces.traction(u).sum() == pytest.approx(0.0, abs=1e-9)
    up = MASS * G0 * (np.cos(theta) - np.sin(theta)) / 4  # the left (uphill) wheels
    down = MASS * G0 * (np.cos(theta) + np.sin(theta)) / 4
    np.testing.assert_allclose(forces.normal(u), [up, up, down, down], atol=1e-9)
    assert forces.residual(u) < 1e-9


def test_casters_carry_no_traction_or_side_force(base_robot):
    """Two driven wheels and two casters (an omni in a second layout): exact zeros, A C = D."""
    smap = stability_map(base_robot, Plane(np.radians(8), 0.3), State(0.0, 0.0, 1.2, 0.8, 0.3),
                         "compliant")
    rotation, com = smap.motion.rotation, smap.motion.com_position
    for kinds in (("wheel", "caster", "caster", "wheel"), ("caster", "omni", "wheel", "caster")):
        wheels = Wheels.points(np.asarray(base_robot.wheels.hubs), kinds=kinds)
        points = com + wheels.hubs @ rotation.T
        normals = Plane(np.radians(8), 0.3).normal(points[:, 0], points[:, 1])
        frames = contact.contact_frames(normals, points, com, rotation)
        matrix = contact.contact_matrix(frames, "compliant", wheels.carries)
        forces = contact.solve_contact(matrix, smap.wrench, ContactModel("compliant"), wheels)
        u = np.array([1.5, -2.0])
        casters = np.array([k == "caster" for k in kinds])
        no_side = np.array([k != "wheel" for k in kinds])
        assert np.all(forces.traction(u)[casters] == 0.0)
        assert np.all(forces.lateral(u)[no_side] == 0.0)
        assert np.all(wheels.stiffness[casters, 0] == 0.0)
        d = smap.wrench(u)
        assert np.linalg.norm(matrix @ forces.forces(u) - d) < 1e-9 * (1 + np.abs(d).max())


@settings(max_examples=10, deadline=None)
@given(state=base_states, rhos=st.lists(st.floats(0.05, 1.5), min_size=2, max_size=2))
def test_fac_monotone_in_rho(base_robot, waves, state, rhos):
    low, high = sorted(rhos)
    grid = AccelerationGrid.base()
    counts = [state_fac(stability_map(base_robot, waves, state, ContactModel("compliant", r)),
                        grid) for r in (low, high)]
    assert counts[0] <= counts[1]


def test_bad_stiffness_is_refused(base_robot):
    from mm_fac.errors import InputError

    for bad in (np.ones((4, 2)), -np.ones((4, 3)), np.zeros((4, 3)), np.full((4, 3), np.nan)):
        with pytest.raises(InputError, match="stiffness"):
            base_robot.wheels.with_stiffness(bad)
    data = base_robot.wheels.as_dict()
    assert np.array_equal(Wheels.from_dict(data).stiffness, base_robot.wheels.stiffness)
    data.pop("stiffness")
    np.testing.assert_allclose(Wheels.from_dict(data).stiffness, np.tile([1, 1, 0.5], (4, 1)))


def test_fast_equals_brute_on_a_few_states(base_robot, waves):
    grid = AccelerationGrid.base()
    for state in (State(0.5, -1.0, 0.3, 1.0, 0.4), State(-2.0, 1.5, 2.5, -0.8, -0.6)):
        smap = stability_map(base_robot, waves, state, "compliant")
        assert fac.count(smap.G, smap.h, grid) == fac.count_brute(smap.G, smap.h, grid)


def test_fast_equals_brute_with_the_arm(arm_robot, waves):
    """The 4-D count (base and two arm joints) of a moving state: fast == brute."""
    grid = AccelerationGrid.with_arm(points=14)
    state = State(0.3, 0.8, -0.6, 0.9, -0.3, arm_angles=[0.5, -0.4], arm_rates=[0.6, 0.2])
    smap = stability_map(arm_robot, waves, state, "compliant")
    count = fac.count(smap.G, smap.h, grid)
    assert count == fac.count_brute(smap.G, smap.h, grid) > 0


def test_friction_shares_the_traction_the_light_wheels_cannot_hold(base_robot):
    """Parked facing up 25 deg: the springs' equal traction slips the light front wheels
    (lateral: unstable), but the rear ones take the rest: stable, the front wheels at their
    limit ``rho N_front``, the rear ones ``(m g sin - 2 rho N_front) / 2``, the normals the
    springs'."""
    slope = np.radians(25.0)
    state = State(0.0, 0.0, 0.0)
    u = np.zeros(2)
    assert not stability_map(base_robot, Plane(slope), state, "lateral").forces.feasible(u)
    forces = stability_map(base_robot, Plane(slope), state, "compliant").forces
    assert forces.feasible(u)
    springs = forces.minimum_norm(u)
    shared = forces.forces(u)
    n = 4
    np.testing.assert_allclose(shared[n:2 * n], springs[n:2 * n], rtol=0, atol=1e-9)
    front = shared[n:2 * n][[0, 3]]
    weight = MASS * G0
    np.testing.assert_allclose(shared[[0, 3]], RHO * front, rtol=1e-6)
    np.testing.assert_allclose(shared[[1, 2]], (weight * np.sin(slope) - 2 * RHO * front[0]) / 2,
                               rtol=1e-6)
    assert forces.residual(u) < 1e-9
