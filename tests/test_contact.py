"""Contact forces and constraints: closed-form cases, force balance, two dynamics paths."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.motion.kinematics import base_motion
from mm_fac.motion.state import State
from mm_fac.physics import contact, dynamics
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import stability_map
from mm_fac.world.terrain import Plane

G0 = 9.81
MASS = 10.0  # [kg] the chassis, from the URDF (test_geometry_read_from_urdf)
HALF = 0.6  # half wheelbase = half track = CoM height above the contacts, from the URDF


def test_geometry_read_from_urdf(base_robot):
    assert base_robot.base_mass == pytest.approx(MASS)
    assert np.allclose(np.abs(base_robot.wheels.hubs), HALF)


@pytest.mark.parametrize("model", contact.CONTACT_MODELS)
def test_rest_on_flat_ground(base_robot, model):
    m = stability_map(base_robot, Plane(0.0), State(0, 0, 0.7), contact_model=model)
    u = np.zeros(2)
    np.testing.assert_allclose(m.forces.normal(u), MASS * G0 / 4, atol=1e-10)
    np.testing.assert_allclose(m.forces.traction(u), 0, atol=1e-10)
    np.testing.assert_allclose(m.forces.lateral(u), 0, atol=1e-10)
    assert m.forces.residual(u) < 1e-10
    assert m.forces.rank == (5 if model == "paper" else 6)


@pytest.mark.parametrize("slope_deg", [5, 10, 20, 30])
def test_rest_facing_up_an_incline(base_robot, slope_deg):
    theta = np.radians(slope_deg)
    m = stability_map(base_robot, Plane(theta, 0.3), State(1, 2, 0.3))
    u = np.zeros(2)
    assert m.forces.normal(u).sum() == pytest.approx(MASS * G0 * np.cos(theta), abs=1e-9)
    assert m.forces.traction(u).sum() == pytest.approx(MASS * G0 * np.sin(theta), abs=1e-9)
    assert m.forces.residual(u) < 1e-9


@pytest.mark.parametrize("vdot", [-3.0, 1.0, 2.5])
def test_flat_ground_load_transfer(base_robot, vdot):
    """Braking/accelerating: each front wheel loses m vdot h / (2 L), each rear one gains it."""
    m = stability_map(base_robot, Plane(0.0), State(0, 0, 0.0))
    normal = m.forces.normal([vdot, 0.0])
    transfer = MASS * vdot * HALF / (2 * 2 * HALF)
    np.testing.assert_allclose(normal, MASS * G0 / 4 + transfer * np.array([-1, 1, 1, -1]),
                               atol=1e-10)
    np.testing.assert_allclose(m.forces.traction([vdot, 0.0]), MASS * vdot / 4, atol=1e-10)


def test_flat_ground_yaw_acceleration(base_robot):
    """A pure yaw acceleration: tractions form a couple I_zz heading_accel, loads unchanged."""
    m = stability_map(base_robot, Plane(0.0), State(0, 0, 0.0), "paper")
    traction = m.forces.traction([0.0, 3.0])
    izz = base_robot.base_inertia[2, 2]
    # right wheels push forward, left backward; moment = sum(T_i * (-y_i)) = 4 * T * 0.6
    np.testing.assert_allclose(traction, izz * 3.0 / (4 * HALF) * np.array([-1, -1, 1, 1]),
                               atol=1e-10)
    np.testing.assert_allclose(m.forces.normal([0.0, 3.0]), MASS * G0 / 4, atol=1e-10)


def test_arm_at_home_shifts_the_loads_by_its_moment(arm_robot):
    m = stability_map(arm_robot, Plane(0.0), State(0, 0, 0.0, arm_angles=[0, 0]))
    total = arm_robot.total_mass
    com_x = arm_robot.com([0, 0])[0]
    normal = m.forces.normal(np.zeros(4))
    front = total * G0 / 2 * (HALF + com_x) / (2 * HALF)  # each front wheel
    rear = total * G0 / 2 - front
    np.testing.assert_allclose(normal, [front, rear, rear, front], atol=1e-9)
    assert com_x > 0.05  # the forearm reaches forward: front wheels carry more


@pytest.mark.parametrize("slope_deg", [5, 10, 20])
def test_side_slope_residual(base_robot, slope_deg):
    """The paper's A cannot push sideways: residual m g sin(theta); the lateral model's ~0."""
    theta = np.radians(slope_deg)
    terrain = Plane(theta, np.pi / 2)  # rises to the north; facing east it rises to the left
    paper = stability_map(base_robot, terrain, State(0, 0, 0.0), "paper")
    lateral = stability_map(base_robot, terrain, State(0, 0, 0.0), contact_model="lateral")
    u = np.zeros(2)
    assert paper.forces.residual(u) == pytest.approx(MASS * G0 * np.sin(theta), rel=1e-9)
    assert lateral.forces.residual(u) < 1e-9
    # the lateral model's closed form: L_i = m g sin/4, uphill (left) wheels lose m g sin / 4
    np.testing.assert_allclose(lateral.forces.lateral(u), MASS * G0 * np.sin(theta) / 4,
                               atol=1e-9)
    up = MASS * G0 * (np.cos(theta) - np.sin(theta)) / 4
    down = MASS * G0 * (np.cos(theta) + np.sin(theta)) / 4
    np.testing.assert_allclose(lateral.forces.normal(u), [up, up, down, down], atol=1e-9)


def test_side_slope_lateral_limit_at_rest(base_robot):
    """At rest across a slope, the uphill wheels slip when tan(theta) > rho / (1 + rho)."""
    limit = np.arctan(0.7 / 1.7)
    for theta, expected in ((limit - 1e-6, True), (limit + 1e-6, False)):
        m = stability_map(base_robot, Plane(theta, np.pi / 2), State(0, 0, 0.0),
                          contact_model="lateral")
        assert m.forces.feasible(np.zeros(2)) is expected


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-np.pi, np.pi),
       v=st.floats(-1.5, 1.5), rate=st.floats(-1, 1), u=st.lists(st.floats(-5, 5), min_size=2,
                                                                 max_size=2))
def test_lateral_model_balances_forces(base_robot, waves, x, y, heading, v, rate, u):
    """A C = D wherever A has full rank (the lateral model's 6 x 12 A on the sinusoid)."""
    m = stability_map(base_robot, waves, State(x, y, heading, v, rate),
                      contact_model=ContactModel("lateral", rcond=1e-12))
    assert m.forces.rank == 6
    d = m.wrench(u)
    assert np.linalg.norm(m.forces.matrix @ m.forces.forces(u) - d) < 1e-8 * (1 + np.abs(d).max())


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-np.pi, np.pi),
       v=st.floats(-1.5, 1.5), rate=st.floats(-1, 1),
       phi=st.lists(st.floats(-3, 3), min_size=2, max_size=2),
       phi_rate=st.lists(st.floats(-2, 2), min_size=2, max_size=2))
def test_composed_rnea_equals_base_newton_euler_plus_arm_wrench(arm_robot, waves, x, y, heading,
                                                                v, rate, phi, phi_rate):
    """Two independent paths to D: composed-model RNEA == eq. 19-27 + F0/M0 (eq. 37-38)."""
    _assert_two_paths_agree(waves, arm_robot, State(x, y, heading, v, rate, arm_angles=phi,
                                                    arm_rates=phi_rate))


def _assert_two_paths_agree(waves, robot, state):
    motion = base_motion(waves, robot.wheels, state)
    whole = dynamics.required_wrench(robot, motion, state)
    parts = dynamics.base_wrench(robot, motion) + dynamics.arm_reaction_wrench(robot, motion,
                                                                              state)
    np.testing.assert_allclose(whole.offset, parts.offset, atol=1e-9)
    np.testing.assert_allclose(whole.gain, parts.gain, atol=1e-9)


def test_example_robot_data_arm_paths_agree(waves):
    arm = load_robot("paper_z1")
    _assert_two_paths_agree(waves, arm, State(0.3, 0.2, 0.4, 0.8, 0.2,
                                              arm_angles=np.linspace(-0.5, 0.5, arm.n_arm),
                                              arm_rates=np.linspace(0.3, -0.3, arm.n_arm)))


def test_static_arm_wrench_is_its_weight(arm_robot):
    """At rest the arm's reaction on the chassis is its weight at its CoM."""
    state = State(0, 0, 0.0, arm_angles=[0.4, -0.7])
    motion = base_motion(Plane(0.0), arm_robot.wheels, state)
    wrench = dynamics.arm_reaction_wrench(arm_robot, motion, state).offset
    arm_mass = arm_robot.total_mass - arm_robot.base_mass
    # the chassis CoM is the origin
    arm_com = (arm_robot.com([0.4, -0.7]) * arm_robot.total_mass) / arm_mass
    np.testing.assert_allclose(wrench[:3], [0, 0, arm_mass * G0], atol=1e-10)
    np.testing.assert_allclose(wrench[3:], np.cross(arm_com, [0, 0, arm_mass * G0]), atol=1e-10)


def test_constraints_match_forces(arm_robot, waves):
    m = stability_map(arm_robot, waves, State(0.5, -0.5, 1.0, 0.8, 0.3, arm_angles=[0.2, 0.1]),
                      "paper")
    rng = np.random.default_rng(3)
    seen = set()
    for u in rng.uniform(-5, 5, size=(20, 4)):
        n, t = m.forces.normal(u), m.forces.traction(u)
        expected = bool(np.all(n >= 0) and np.all(np.abs(t) <= 0.7 * n))
        assert m.forces.feasible(u) == expected
        seen.add(expected)
    assert seen == {True, False}  # feasible and infeasible controls were sampled (9 of 20)


def test_bad_contact_inputs(base_robot, arm_robot):
    with pytest.raises(InputError, match="contact model"):
        stability_map(base_robot, Plane(0.0), State(0, 0, 0), contact_model="soft")
    with pytest.raises(InputError, match="rho"):
        stability_map(base_robot, Plane(0.0), State(0, 0, 0), ContactModel(rho=-1))
    for field, value in (("rho", "a"), ("rho", None), ("rcond", "x"), ("rho", True)):
        with pytest.raises(InputError, match=f"{field} must be a number, got {value!r}"):
            ContactModel(**{field: value})
    with pytest.raises(InputError, match=r"rcond must be in \[0, 1\)"):
        ContactModel(rcond=1.0)
    assert ContactModel.from_dict(ContactModel("lateral", 0.4, 0.05).as_dict()) == \
        ContactModel("lateral", 0.4, 0.05)
    with pytest.raises(InputError, match="arm joints"):
        stability_map(arm_robot, Plane(0.0), State(0, 0, 0))
