"""Tests of mm_fac.robot.model on the paper robot: URDF -> Pinocchio against an independent D-H
chain and hand sums, the example-robot-data arms on its base, and the loader's errors."""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.conventions import WHEEL_NAMES
from mm_fac.errors import InputError, RobotModelError
from mm_fac.robot.model import RobotSpec, load_robot
from mm_fac.robot.urdf import shipped_dir

WHEEL_CONTACT_FRAMES = tuple(f"wheel_{n}_contact" for n in WHEEL_NAMES)


def urdf_path(name: str) -> pathlib.Path:
    return shipped_dir() / f"{name}.urdf"


# ---------------------------------------------------------------- independent reference model
# Craig's modified D-H, tables 1-2 of the paper (rows: alpha_{i-1}, a_{i-1}, d_i); theta_i = phi_i
# for the two joints, 0 for the fixed tool frame.
DH_TABLE = [
    (0.0, 0.0, 0.40),
    (math.pi / 2, 0.75, 0.0),
    (0.0, 0.75, 0.0),
]
MOUNT_IN_B = np.array([0.0, 0.0, 0.6])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def dh_modified(alpha_prev: float, a_prev: float, theta: float, d: float) -> np.ndarray:
    """T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)."""
    return rot_x(alpha_prev) @ trans(x=a_prev) @ rot_z(theta) @ trans(z=d)


def dh_frames(phi1: float, phi2: float) -> list[np.ndarray]:
    """[T_01, T_02, T_03]: D-H frames 1..3 in frame 0 (arm_base)."""
    thetas = [phi1, phi2, 0.0]
    out, T = [], np.eye(4)
    for (alpha, a, d), th in zip(DH_TABLE, thetas, strict=True):
        T = T @ dh_modified(alpha, a, th, d)
        out.append(T)
    return out


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF rpy: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = map(
        float, (np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y))
    )
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def parse_inertials(path: pathlib.Path) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """link name -> (mass, CoM in link frame, inertia 3x3 about CoM in link axes), by xml."""
    out = {}
    for link in ET.parse(path).getroot().findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        origin = inertial.find("origin")
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        mass = float(inertial.find("mass").get("value"))
        i = inertial.find("inertia").attrib
        inertia = np.array(
            [
                [float(i["ixx"]), float(i["ixy"]), float(i["ixz"])],
                [float(i["ixy"]), float(i["iyy"]), float(i["iyz"])],
                [float(i["ixz"]), float(i["iyz"]), float(i["izz"])],
            ]
        )
        R = rpy_matrix(*rpy)
        out[link.get("name")] = (mass, xyz, R @ inertia @ R.T)
    return out


def pin_frame_in_frame(model: pin.Model, q: np.ndarray, target: str, ref: str) -> np.ndarray:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[model.getFrameId(ref)].actInv(data.oMf[model.getFrameId(target)])
    return M.homogeneous


angles = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)


# ---------------------------------------------------------------- kinematics
@settings(max_examples=60, deadline=None)
@given(phi1=angles, phi2=angles)
def test_arm_fk_matches_modified_dh(arm_robot, phi1: float, phi2: float) -> None:
    arm_model = pin.buildModelFromUrdf(str(urdf_path("paper_arm")))
    q = np.array([phi1, phi2])
    T01, T02, T03 = dh_frames(phi1, phi2)
    np.testing.assert_allclose(
        pin_frame_in_frame(arm_model, q, "arm_tool", "arm_base"), T03, atol=1e-12
    )
    np.testing.assert_allclose(
        pin_frame_in_frame(arm_model, q, "arm_link1", "arm_base"), T01, atol=1e-12
    )
    np.testing.assert_allclose(
        pin_frame_in_frame(arm_model, q, "arm_link3", "arm_base"), T02, atol=1e-12
    )
    # composed robot: tool in the chassis frame B = TransZ(mount) T03
    qc = arm_robot.configuration(q)
    expected = trans(*MOUNT_IN_B) @ T03
    np.testing.assert_allclose(
        pin_frame_in_frame(arm_robot.model, qc, "arm_tool", "chassis"), expected, atol=1e-12
    )


def test_dh_home_tool_position() -> None:
    # analytic: at phi = 0 the tool is at x = a1 + a2 = 1.5, z = d1 = 0.40 in frame 0
    np.testing.assert_allclose(dh_frames(0.0, 0.0)[2][:3, 3], [1.5, 0.0, 0.4], atol=1e-15)
    # phi2 = pi/2 raises the forearm straight up (alpha1 = pi/2 makes joint 2 horizontal)
    np.testing.assert_allclose(dh_frames(0.0, math.pi / 2)[2][:3, 3], [0.75, 0.0, 1.15], atol=1e-12)


# ---------------------------------------------------------------- mass properties
# link -> D-H frame it is rigidly attached to (0, 1, 2; link 2 is fixed to frame 1)
LINK_FRAME = {"arm_link1": 1, "arm_link2": 1, "arm_link3": 2}


def hand_mass_com(phi1: float, phi2: float) -> tuple[float, np.ndarray]:
    base = parse_inertials(urdf_path("paper_base"))
    arm = parse_inertials(urdf_path("paper_arm"))
    assert set(base) == {"chassis"}
    assert set(arm) == set(LINK_FRAME)
    frames = [np.eye(4), *dh_frames(phi1, phi2)]
    m_chassis, c_chassis, _ = base["chassis"]
    total, moment = m_chassis, m_chassis * c_chassis
    for name, (m, c_link, _) in arm.items():
        T = trans(*MOUNT_IN_B) @ frames[LINK_FRAME[name]]
        total += m
        moment = moment + m * (T[:3, :3] @ c_link + T[:3, 3])
    return total, moment / total


@pytest.mark.parametrize(
    "phi", [(0.0, 0.0), (0.5, -1.0), (math.pi / 2, math.pi / 2), (-2.0, 3.0), (3.1, -0.2)]
)
def test_total_mass_and_com_match_hand_sum(arm_robot, phi) -> None:
    mass, com = hand_mass_com(*phi)
    assert arm_robot.total_mass == pytest.approx(mass, abs=1e-12)
    assert mass == pytest.approx(11.5)
    np.testing.assert_allclose(arm_robot.com(np.array(phi)), com, atol=1e-12)


def test_home_com_analytic(arm_robot) -> None:
    # at home: column CoM (0,0,0.8), offset CoM (0.375,0,1.0), forearm CoM (1.125,0,1.0)
    expected = 0.5 * np.array([0.375 + 1.125, 0.0, 0.8 + 1.0 + 1.0]) / 11.5
    np.testing.assert_allclose(arm_robot.com(), expected, atol=1e-12)


def test_arm_link_inertias_in_pinocchio() -> None:
    # column inertia is rotated so its x (Ixx = 75e-6) lies along frame 1's z
    arm_model = pin.buildModelFromUrdf(str(urdf_path("paper_arm")))
    I1 = arm_model.inertias[arm_model.getJointId("arm_joint1")]
    # joint 1 body = column + offset (both 0.5 kg) merged
    assert I1.mass == pytest.approx(1.0)
    np.testing.assert_allclose(I1.lever, [0.1875, 0.0, -0.1], atol=1e-12)
    col = parse_inertials(urdf_path("paper_arm"))["arm_link1"][2]
    np.testing.assert_allclose(np.diag(col), [2.5e-3, 2.5e-3, 75e-6], atol=1e-15)


# ---------------------------------------------------------------- base
def test_base_reads_urdf(arm_robot, base_robot) -> None:
    base = base_robot  # short name: this test reads many of its fields
    assert base.base_mass == 10.0
    assert base.total_mass == 10.0
    assert not base.carries_arm and base.n_arm == 0
    assert base.model.nq == 7 and base.model.nv == 6
    np.testing.assert_allclose(
        base.base_inertia, 10 * (1.2**2 + 1.2**2) / 12 * np.eye(3), atol=1e-12
    )
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])  # FL, RL, RR, FR
    expected = np.column_stack([0.6 * signs, np.full(4, -0.6)])
    np.testing.assert_allclose(base.wheels.hubs, expected, atol=1e-15)
    assert base.wheels.names == WHEEL_NAMES
    np.testing.assert_allclose(base.arm_mount, MOUNT_IN_B)
    np.testing.assert_allclose(base.com(), np.zeros(3), atol=1e-15)
    # counter-clockwise seen from above
    xy = base.wheels.hubs[:, :2]
    area2 = sum(xy[i, 0] * xy[(i + 1) % 4, 1] - xy[i, 1] * xy[(i + 1) % 4, 0] for i in range(4))
    assert area2 > 0
    # the composed robot shares the base
    assert arm_robot.base_mass == base.base_mass
    np.testing.assert_array_equal(arm_robot.wheels.hubs, base.wheels.hubs)
    assert arm_robot.model.nq == 9 and arm_robot.model.nv == 8
    wa = arm_robot.without_arm()
    assert wa.total_mass == 10.0 and wa.n_arm == 0
    np.testing.assert_array_equal(wa.arm_mount, arm_robot.arm_mount)


def test_paper_arm_limits_and_home(arm_robot) -> None:
    assert arm_robot.arm_joint_names == ("arm_joint1", "arm_joint2")
    np.testing.assert_allclose(arm_robot.arm_lower, [-math.pi, -math.pi])
    np.testing.assert_allclose(arm_robot.arm_upper, [math.pi, math.pi])
    assert np.all(arm_robot.arm_velocity_limit > 0)
    np.testing.assert_array_equal(arm_robot.arm_home, [0.0, 0.0])
    q = arm_robot.configuration([0.1, 0.2])
    np.testing.assert_allclose(q[:7], [0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(q[arm_robot.arm_q_indices()], [0.1, 0.2])
    with pytest.raises(InputError, match=r"shape \(2,\)"):
        arm_robot.configuration([0.1])
    with pytest.raises(ValueError):
        arm_robot.wheels.hubs[0, 0] = 1.0  # read-only


def test_wheels_are_massless_visuals(base_robot) -> None:
    names = {g.name for g in base_robot.visual_model.geometryObjects}
    assert len(names) == 5  # chassis box + four wheels
    for frame in WHEEL_CONTACT_FRAMES:
        link = ET.parse(urdf_path("paper_base")).getroot().find(f"link[@name='{frame}']")
        assert link is not None and link.find("inertial") is None


@settings(max_examples=20, deadline=None)
@given(phi1=angles, phi2=angles)
def test_composed_urdf_equals_programmatic(arm_robot, phi1: float, phi2: float) -> None:
    path = urdf_path("paper_mobile_manipulator")
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert model.nq == arm_robot.model.nq and model.nv == arm_robot.model.nv
    assert pin.computeTotalMass(model) == pytest.approx(arm_robot.total_mass, abs=1e-12)
    q = np.zeros(model.nq)
    q[6] = 1.0
    arm_q = [model.joints[model.getJointId(n)].idx_q for n in arm_robot.arm_joint_names]
    q[arm_q] = [phi1, phi2]
    com = pin.centerOfMass(model, model.createData(), q)
    np.testing.assert_allclose(com, arm_robot.com([phi1, phi2]), atol=1e-12)
    for frame in ("arm_tool", "arm_link3", *WHEEL_CONTACT_FRAMES):
        np.testing.assert_allclose(
            pin_frame_in_frame(model, q, frame, "chassis"),
            pin_frame_in_frame(arm_robot.model, arm_robot.configuration([phi1, phi2]), frame,
                               "chassis"),
            atol=1e-12,
        )
    # same inertia at the root joint (whole-body CRBA agrees)
    M1 = pin.crba(model, model.createData(), q)
    M2 = pin.crba(arm_robot.model, arm_robot.model.createData(),
                  arm_robot.configuration([phi1, phi2]))
    np.testing.assert_allclose(np.triu(M1), np.triu(M2), atol=1e-12)


# ---------------------------------------------------------------- example-robot-data arms
def test_z1_mounts() -> None:
    r = load_robot("paper_z1")
    assert r.n_arm == 6
    assert r.model.nq == 13 and r.model.nv == 12
    # arm mass summed from the z1 URDF itself (locking the gripper joint keeps its mass)
    z1_file = pathlib.Path(r.urdf_paths[1])
    assert z1_file.is_file() and z1_file.name == "z1.urdf"
    arm_mass = sum(m for m, _, _ in parse_inertials(z1_file).values())
    assert arm_mass > 1.0
    assert r.total_mass == pytest.approx(10.0 + arm_mass, abs=1e-9)
    assert r.com()[2] > 0  # the arm sits on top of the chassis


@pytest.mark.parametrize("robot, n", [("paper_ur5", 6), ("paper_asr_twodof", 2)])
def test_other_erd_arms(robot: str, n: int) -> None:
    r = load_robot(robot)
    assert r.n_arm == n
    arm_mass = sum(m for m, _, _ in parse_inertials(pathlib.Path(r.urdf_paths[1])).values())
    assert r.total_mass == pytest.approx(10.0 + arm_mass, abs=1e-9)


def test_no_arm_and_arm_by_path(tmp_path) -> None:
    assert load_robot("paper", with_arm=False).n_arm == 0
    assert load_robot("paper").without_arm().total_mass == 10.0
    description = tmp_path / "mine.toml"
    description.write_text(f'urdf = "{urdf_path("paper_base")}"\n[arm]\n'
                           f'urdf = "{urdf_path("paper_arm")}"\nmount = "arm_mount"\n')
    r = load_robot(description)
    assert r.n_arm == 2 and r.total_mass == pytest.approx(11.5) and r.name == "mine"
    assert r.spec.robot == str(description) and r.spec.load().n_arm == 2


# ---------------------------------------------------------------- errors
def write(tmp_path: pathlib.Path, text: str, name: str = "robot.urdf") -> pathlib.Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_missing_file(tmp_path) -> None:
    with pytest.raises(RobotModelError, match=r"robot URDF not found: .*nope\.urdf"):
        load_robot(tmp_path / "nope.urdf")
    description = write(tmp_path, f'urdf = "{urdf_path("paper_base")}"\n[arm]\n'
                        'urdf = "nope.urdf"\nmount = "arm_mount"\n', "arm.toml")
    with pytest.raises(RobotModelError, match=r"arm URDF not found: .*nope\.urdf"):
        load_robot(description)
    with pytest.raises(RobotModelError, match=r"unknown robot 'nope'.*'paper', 'paper_asr"):
        load_robot("nope")


def test_malformed_xml(tmp_path) -> None:
    p = write(tmp_path, "<robot name='x'><link name='chassis'></robot>", "bad.urdf")
    with pytest.raises(RobotModelError, match=r"bad\.urdf is malformed XML"):
        load_robot(p)
    q = write(tmp_path, "<sdf version='1.6'/>", "sdf.urdf")
    with pytest.raises(RobotModelError, match=r"sdf\.urdf is not a URDF.*<sdf>"):
        load_robot(q)


def base_text(
    drop_inertial: bool = False,
    drop_wheel: tuple[str, ...] = (),
    drop_mount: bool = False,
    com_x: float = 0.0,
) -> str:
    root = ET.parse(urdf_path("paper_base")).getroot()
    if drop_inertial:
        chassis = root.find("link[@name='chassis']")
        chassis.remove(chassis.find("inertial"))
    if com_x:
        root.find("link[@name='chassis']/inertial/origin").set("xyz", f"{com_x} 0 0")
    drops = list(drop_wheel)
    if drop_mount:
        drops.append("arm_mount")
    for name in drops:
        root.remove(root.find(f"link[@name='{name}']"))
        root.remove(next(j for j in root.findall("joint") if j.find("child").get("link") == name))
    return ET.tostring(root, encoding="unicode")


def test_missing_chassis_inertial(tmp_path) -> None:
    p = write(tmp_path, base_text(drop_inertial=True))
    with pytest.raises(RobotModelError, match=r"robot\.urdf: the chassis .*'chassis'.* no mass"):
        load_robot(p)


def test_chassis_com_off_origin_moves_frame_b(tmp_path, base_robot) -> None:
    """B is the composed centre of mass, wherever the root link's origin is."""
    base = load_robot(write(tmp_path, base_text(com_x=0.1)))
    np.testing.assert_allclose(base.wheels.hubs, base_robot.wheels.hubs - [0.1, 0, 0],
                               atol=1e-15)
    np.testing.assert_allclose(base.base_inertia, base_robot.base_inertia, atol=1e-15)
    np.testing.assert_allclose(base.com(), 0.0, atol=1e-15)


def test_three_contact_frames_stand_two_do_not(tmp_path) -> None:
    three = load_robot(write(tmp_path, base_text(drop_wheel=("wheel_rear_right_contact",))))
    assert three.wheels.names == ("front_left", "rear_left", "front_right")
    p = write(tmp_path, base_text(drop_wheel=("wheel_rear_right_contact",
                                              "wheel_rear_left_contact")), "two.urdf")
    with pytest.raises(RobotModelError, match=r"at least 3 ground contacts, got 2"):
        load_robot(p)


def test_missing_mount_frame(tmp_path) -> None:
    p = write(tmp_path, base_text(drop_mount=True))
    mounted = write(tmp_path, f'urdf = "{p}"\n[arm]\nurdf = "paper"\nmount = "arm_mount"\n',
                    "mounted.toml")
    with pytest.raises(RobotModelError, match=r"lacks the arm mount frame 'arm_mount'"):
        load_robot(mounted)
    # the base alone works without it
    assert load_robot(p).total_mass == 10.0
    assert load_robot(mounted, with_arm=False).total_mass == 10.0


def test_unknown_arm_name(tmp_path) -> None:
    p = write(tmp_path, 'urdf = "paper_base.urdf"\n[arm]\nurdf = "kuka"\nmount = "arm_mount"\n',
              "kuka.toml")
    with pytest.raises(RobotModelError, match=r"unknown arm 'kuka'.*'paper', 'z1', 'ur5'"):
        load_robot(p)


def test_one_file_robot_is_the_composed_one(arm_robot) -> None:
    """paper_mobile_manipulator.urdf alone: the arm found as the longest movable chain."""
    robot = load_robot(urdf_path("paper_mobile_manipulator"))
    assert robot.arm_joint_names == arm_robot.arm_joint_names and robot.arm_name == "chain"
    assert robot.total_mass == pytest.approx(arm_robot.total_mass, abs=1e-12)
    np.testing.assert_allclose(robot.arm_mount, arm_robot.arm_mount, atol=1e-15)
    np.testing.assert_array_equal(robot.wheels.hubs, arm_robot.wheels.hubs)
    for phi in ([0.0, 0.0], [0.4, -1.1]):
        np.testing.assert_allclose(robot.com(phi), arm_robot.com(phi), atol=1e-12)
    assert robot.without_arm().total_mass == pytest.approx(10.0)


@pytest.mark.parametrize("name", ["paper_base", "paper_arm", "paper_mobile_manipulator", "husky"])
def test_shipped_urdfs_validate_with_an_independent_parser(name: str) -> None:
    """yourdfpy (a second URDF parser) accepts each file; its masses match Pinocchio's."""
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(urdf_path(name)), build_scene_graph=False,
                              load_meshes=False)
    assert urdf.validate()
    mass = sum(link.inertial.mass for link in urdf.robot.links if link.inertial is not None)
    model = pin.buildModelFromUrdf(str(urdf_path(name)), pin.JointModelFreeFlyer())
    assert mass == pytest.approx(pin.computeTotalMass(model), abs=1e-12)


def test_spec_rebuilds_a_base_without_mount_frame_from_another_folder(tmp_path, monkeypatch
                                                                      ) -> None:
    (tmp_path / "robots").mkdir()
    write(tmp_path / "robots", base_text(drop_mount=True))
    monkeypatch.chdir(tmp_path)
    base = load_robot("robots/robot.urdf")  # a relative path
    assert base.spec.robot == str((tmp_path / "robots" / "robot.urdf").resolve())
    assert not base.spec.with_arm
    monkeypatch.chdir(tmp_path / "robots")
    again = RobotSpec.from_dict(base.spec.as_dict()).load()
    assert again.total_mass == base.total_mass and again.n_arm == 0


def test_locked_angles_are_checked(arm_robot) -> None:
    with pytest.raises(InputError, match=r"arm_joint1 = 4.71239 rad not in \[-3.14159"):
        arm_robot.locked(np.radians([270.0, 0.0]))
    with pytest.raises(InputError, match="needs 2 arm angles"):
        arm_robot.locked(None)
    with pytest.raises(InputError, match="has no arm"):
        load_robot("paper", with_arm=False).locked([0.0])
    held = arm_robot.locked([0.1, 0.2])
    with pytest.raises(InputError, match="is locked already"):
        held.locked([0.1, 0.2])
    assert held.spec.held == (0.1, 0.2) and held.spec.load().held_arm_angles.tolist() == [0.1, 0.2]


def test_arm_properties_say_what_they_hold(arm_robot, base_robot) -> None:
    """``has_free_arm``: arm accelerations are controls; ``carries_arm``: an arm is mounted;
    ``unlocked_robot``: what a locked or partly held robot was made from."""
    locked = arm_robot.locked([0.0, 0.8])
    held = load_robot("paper_z1").with_free_joints(["joint2"])
    rows = [(base_robot, False, False, None), (arm_robot, True, True, None),
            (locked, False, True, arm_robot), (held, True, True, held.unlocked_robot)]
    for robot, free, carries, unlocked in rows:
        assert (robot.has_free_arm, robot.carries_arm) == (free, carries), robot.name
        assert robot.unlocked_robot is unlocked, robot.name
    assert held.unlocked_robot is not None and held.unlocked_robot.n_arm == 6
    assert [r.arm_mode for r, *_ in rows] == ["none", "free", "locked", "free"]
