"""load_robot on real robot layouts: a base_footprint root, mass spread over links, wheels on
continuous joints, one-file mobile manipulators; checked against independently built Pinocchio
models and hand-written geometry; the loader's errors; old trajectory specs."""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mm_fac
from mm_fac.errors import RobotModelError
from mm_fac.robot.model import RobotSpec, load_robot
from mm_fac.robot.urdf import erd_robots_dir, shipped_dir
from mm_fac.robot.wheels import counter_clockwise
from mm_fac.trajectory import Trajectory
from planners.tools.wheel_contacts import restructured_paper_base

PAPER = load_robot("paper", with_arm=False, visuals=False)
HUSKY_UR5 = load_robot("husky_ur5", visuals=False)
TIAGO = load_robot("tiago", visuals=False)
TIAGO_URDF = erd_robots_dir() / "tiago_description/robots/tiago.urdf"


def _write(tmp_path: pathlib.Path, text: str, name: str) -> pathlib.Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------ (a) the paper base, restructured
@settings(max_examples=12, deadline=None)
@given(wheel_mass=st.floats(0.05, 0.5), radius=st.floats(0.02, 0.3),
       com=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.4, 1.0)),
       above=st.floats(-0.2, 0.2))
def test_restructured_paper_base_has_the_paper_base_mass_properties(
        tmp_path_factory, wheel_mass, radius, com, above):
    folder = tmp_path_factory.mktemp("base")
    path = _write(folder, restructured_paper_base(wheel_mass, radius, com, above), "base.urdf")
    robot = load_robot(path, visuals=False)
    assert robot.base_mass == pytest.approx(PAPER.base_mass, abs=1e-12)
    np.testing.assert_allclose(robot.base_inertia, PAPER.base_inertia, atol=1e-12)
    np.testing.assert_allclose(robot.wheels.rest_contacts, PAPER.wheels.rest_contacts, atol=1e-12)
    np.testing.assert_allclose(robot.wheels.radii, radius, atol=0)
    assert robot.wheels.shapes == ("disk",) * 4 and robot.wheels.kinds == ("wheel",) * 4
    assert robot.wheels.joints == ("w0_joint", "w1_joint", "w2_joint", "w3_joint")
    np.testing.assert_allclose(robot.wheels.axes, np.tile([0.0, 1.0, 0.0], (4, 1)), atol=1e-15)
    # the root link sits where the URDF puts it: at -com from B
    footprint = robot.model.frames[robot.model.getFrameId("base_footprint")].placement
    np.testing.assert_allclose(footprint.translation, -np.array(com), atol=1e-12)
    assert robot.n_arm == 0 and robot.drive.kind == "skid"
    assert robot.drive.max_wheel_speed == pytest.approx(4.0 * radius)
    assert "velocity limit 4 rad/s" in robot.drive.sources["max_wheel_speed"]


@pytest.mark.parametrize(("slope_deg", "direction_deg", "heading_deg", "v", "rate"), [
    (0.0, 0.0, 40.0, 0.0, 0.0), (10.0, 0.0, 0.0, 0.0, 0.0), (10.0, 30.0, 100.0, 0.8, 0.4),
    (18.0, -60.0, -150.0, 0.5, -0.6)])
def test_restructured_base_counts_the_paper_base_fac_on_planes(tmp_path, slope_deg,
                                                               direction_deg, heading_deg, v,
                                                               rate):
    """Rim wheels count the paper base's FAC on planes: the chassis lies parallel to a plane,
    so each rim touches at ``h - r z_B``, the paper's point contact (at rest and moving)."""
    robot = load_robot(_write(tmp_path, restructured_paper_base(), "base.urdf"), visuals=False)
    assert robot.wheels.shapes == ("disk",) * 4
    terrain = mm_fac.Plane(np.radians(slope_deg), np.radians(direction_deg))
    state = mm_fac.State(0.5, -0.3, np.radians(heading_deg), v, rate)
    expected = mm_fac.stability_map(PAPER, terrain, state)
    smap = mm_fac.stability_map(robot, terrain, state)
    np.testing.assert_allclose(smap.motion.posture.contacts, expected.motion.posture.contacts,
                               atol=1e-9)
    assert smap.fac() == expected.fac() > 0


# ------------------------------------------------------------------ (b) Husky + UR5
def _independent_husky_ur5() -> tuple[pin.Model, pin.Model]:
    """husky.urdf with a free flyer, and it with the UR5 appended by hand (ur5_arm_ prefix)."""
    husky = pin.buildModelFromUrdf(str(shipped_dir() / "husky.urdf"), pin.JointModelFreeFlyer())
    ur5 = pin.buildModelFromUrdf(str(erd_robots_dir() / "ur_description/urdf/ur5_robot.urdf"))
    for i in range(1, len(ur5.frames)):
        ur5.frames[i].name = "ur5_arm_" + ur5.frames[i].name
    for i in range(1, ur5.njoints):
        ur5.names[i] = "ur5_arm_" + ur5.names[i]
    mount = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, -1.57), np.array([0.3058, 0.0, 0.0065]))
    whole = pin.appendModel(husky, ur5, husky.getFrameId("top_plate_link"), mount)
    return husky, whole


def _com_and_centroidal(model: pin.Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    data = model.createData()
    com = np.array(pin.centerOfMass(model, data, q))
    pin.ccrba(model, data, q, np.zeros(model.nv))
    return com, np.array(data.Ig)


def test_husky_ur5_against_an_independent_model():
    husky, whole = _independent_husky_ur5()
    robot = HUSKY_UR5
    assert robot.n_arm == 6 and robot.arm_name == "ur5"
    assert robot.base_mass == pytest.approx(pin.computeTotalMass(husky), abs=1e-12)
    assert robot.base_mass == pytest.approx(46.034 + 4 * 2.637, abs=1e-12)
    assert robot.total_mass == pytest.approx(pin.computeTotalMass(whole), abs=1e-12)
    # B is the chassis' CoM: base_footprint sits at -c
    chassis_com, chassis_ig = _com_and_centroidal(husky, pin.neutral(husky))
    footprint = robot.model.frames[robot.model.getFrameId("base_footprint")].placement
    np.testing.assert_allclose(footprint.translation, -chassis_com, atol=1e-12)
    np.testing.assert_allclose(robot.base_inertia, chassis_ig[3:, 3:], atol=1e-12)
    rng = np.random.default_rng(3)
    for angles in (np.zeros(6), rng.uniform(-3, 3, 6)):
        q = pin.neutral(whole)
        for name, angle in zip(robot.arm_joint_names, angles, strict=True):
            q[whole.joints[whole.getJointId(name)].idx_q] = angle
        com, ig = _com_and_centroidal(whole, q)
        mine, mine_ig = _com_and_centroidal(robot.model, robot.configuration(angles))
        np.testing.assert_allclose(robot.com(angles), com - chassis_com, atol=1e-12)
        np.testing.assert_allclose(mine, com - chassis_com, atol=1e-12)
        np.testing.assert_allclose(mine_ig, ig, atol=1e-11)


def test_husky_wheels_and_drive_from_the_urdf_geometry():
    robot = HUSKY_UR5
    husky = pin.buildModelFromUrdf(str(shipped_dir() / "husky.urdf"), pin.JointModelFreeFlyer())
    chassis_com = pin.centerOfMass(husky, husky.createData(), pin.neutral(husky))
    base_link = np.array([0.0, 0.0, 0.1651 - 0.03282])  # in base_footprint
    expected = {f"{name}_wheel": base_link + [x, y, 0.03282] - chassis_com
                for name, x, y in (("front_left", 0.256, 0.2854), ("rear_left", -0.256, 0.2854),
                                   ("rear_right", -0.256, -0.2854),
                                   ("front_right", 0.256, -0.2854))}
    assert robot.wheels.names == tuple(expected)  # counter-clockwise from front-left
    np.testing.assert_allclose(robot.wheels.hubs, list(expected.values()), atol=1e-12)
    np.testing.assert_array_equal(robot.wheels.radii, 0.1651)
    # the rims touch the ground plane of base_footprint
    np.testing.assert_allclose(robot.wheels.rest_contacts[:, 2], -chassis_com[2], atol=1e-12)
    drive = robot.drive
    assert (drive.kind, drive.track, drive.max_wheel_speed, drive.max_speed,
            drive.max_heading_rate, drive.reverse) == ("skid", pytest.approx(0.5708), 1.0, 1.0,
                                                       2.0, True)
    assert "control.yaml" in drive.sources["max_speed"]
    np.testing.assert_allclose(robot.arm_mount_rotation, pin.rpy.rpyToMatrix(0, 0, -1.57))
    alone = load_robot(shipped_dir() / "husky.urdf", visuals=False)  # no limits in the URDF
    assert alone.n_arm == 0 and alone.drive.max_wheel_speed is None
    np.testing.assert_allclose(alone.wheels.hubs, robot.wheels.hubs, atol=1e-15)


# ------------------------------------------------------------------ (c) TIAGo
def test_tiago_wheels_casters_drive_and_arm():
    robot = TIAGO
    wheels = robot.wheels
    assert wheels.kinds.count("wheel") == 2 and wheels.kinds.count("caster") == 4
    assert wheels.names == ("caster_front_left_2_link", "wheel_left_joint",
                            "caster_back_left_2_link", "caster_back_right_2_link",
                            "wheel_right_joint", "caster_front_right_2_link")
    np.testing.assert_array_equal(counter_clockwise(wheels.hubs[:, :2]), np.arange(6))
    np.testing.assert_allclose(wheels.radii, [0.025, 0.0985, 0.025, 0.025, 0.0985, 0.025])
    assert wheels.shapes == ("sphere", "disk", "sphere", "sphere", "disk", "sphere")
    np.testing.assert_allclose(wheels.rest_contacts[:, 2], wheels.rest_contacts[0, 2], atol=1e-12)
    drive = robot.drive
    assert drive.kind == "differential" and drive.track == pytest.approx(2 * 0.2022)
    assert drive.max_wheel_speed == pytest.approx(10.152284264 * 0.0985)
    assert "URDF wheel joint" in drive.sources["max_wheel_speed"]
    assert drive.max_heading_rate == pytest.approx(math.radians(120.0))
    assert robot.arm_joint_names == tuple(f"arm_{i}_joint" for i in range(1, 8))
    assert robot.model.nq == 7 + 7 and robot.arm_name == "chain"
    # PAL's tucked arm is home; backwards at most 0.2 m/s
    np.testing.assert_allclose(robot.arm_home, np.radians(
        [11.46, -76.78, -11.46, 111.15, -89.95, 78.5, 0.0]))
    assert drive.max_reverse_speed == 0.2
    assert drive.admits([-0.2, -0.21, 0.9], [0.0, 0.0, 0.0]).tolist() == [True, False, True]


def test_tiago_mass_and_com_against_the_urdf():
    whole = pin.buildModelFromUrdf(str(TIAGO_URDF), pin.JointModelFreeFlyer())
    q = pin.neutral(whole)
    com, ig = _com_and_centroidal(whole, q)
    robot = TIAGO
    assert robot.total_mass == pytest.approx(pin.computeTotalMass(whole), abs=1e-12)
    footprint = robot.model.frames[robot.model.getFrameId("base_footprint")].placement.translation
    zeros = np.zeros(robot.n_arm)  # the URDF's neutral configuration (home is the tucked arm)
    np.testing.assert_allclose(robot.com(zeros), com + footprint, atol=1e-12)
    np.testing.assert_allclose(_com_and_centroidal(robot.model, robot.configuration(zeros))[1], ig,
                               atol=1e-11)
    arm_mass = sum(whole.inertias[i].mass for i in range(1, whole.njoints)
                   if any(whole.names[j] == "arm_1_joint" for j in whole.supports[i]))
    assert robot.base_mass == pytest.approx(robot.total_mass - arm_mass, abs=1e-12)
    base = load_robot("tiago", with_arm=False, visuals=False)
    assert base.total_mass == pytest.approx(robot.base_mass, abs=1e-12) and base.n_arm == 0


# ------------------------------------------------------------------ (d) errors
def _no_wheels(tmp):
    return _write(tmp, '<robot name="r"><link name="body"><inertial><mass value="1"/>'
                  '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
                  '</robot>', "r.urdf")


def _bare_wheels(tmp):
    text = restructured_paper_base().replace("<collision>", "<!--").replace("</collision>", "-->")
    return _write(tmp, text, "r.urdf")


def _two_wheels(tmp):
    text = restructured_paper_base()
    for k in (1, 2):  # two wheel joints become fixed, their links lose the cylinder
        text = text.replace(f'<joint name="w{k}_joint" type="continuous">',
                            f'<joint name="w{k}_joint" type="fixed">')
    return _write(tmp, text, "r.urdf")


def _two_chains(tmp):
    base = restructured_paper_base()
    arms = "".join(
        f'<link name="{side}_{k}"/><joint name="{side}_j{k}" type="revolute">'
        f'<parent link="{side}_{k - 1}" /><child link="{side}_{k}"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for side in ("left", "right") for k in (1, 2))
    mounts = "".join(f'<link name="{s}_0"/><joint name="{s}_fix" type="fixed"><parent '
                     f'link="chassis_link"/><child link="{s}_0"/></joint>'
                     for s in ("left", "right"))
    return _write(tmp, base.replace("</robot>", mounts + arms + "</robot>"), "r.urdf")


def _toml(text):
    return lambda tmp: _write(tmp, text, "r.toml")


HUSKY_ARM = (f'urdf = "{shipped_dir() / "husky.urdf"}"\n[arm]\nurdf = "ur5"\n'
             'mount = "top_plate_link"\nprefix = "ur5_arm_"\n')

ERRORS = {
    "no wheels": (_no_wheels, r"no wheels found in URDF .*r\.urdf.*\*_contact"),
    "wheel without radius": (_bare_wheels, r"wheel 'w0_joint' .*no cylinder or sphere collision"
                                           r" and the description gives no radius"),
    "fewer than 3 contacts": (_two_wheels, r"at least 3 ground contacts, got 2"),
    "ambiguous arm": (_two_chains, r"2 candidate arm chains of 2 movable joints: left_j1, "
                                   r"left_j2; right_j1, right_j2; name the arm's joints"),
    "tiago without description": (lambda tmp: TIAGO_URDF, r"4 candidate arm chains of 15"),
    "arm joint not 1-DoF": (_toml(f'urdf = "{shipped_dir() / "husky.urdf"}"\n[arm]\n'
                                  'joints = ["front_left_wheel"]\n'),
                            r"arm joint 'front_left_wheel' is continuous, not 1-DoF"),
    "unknown key": (_toml('urdf = "x.urdf"\n[wheels]\nradius_m = 0.1\n'),
                    r"unknown key\(s\) \['radius_m'\] in \[wheels\]; valid keys: \['casters'"),
    "unknown top key": (_toml('urdf = "x.urdf"\nmass = 3\n'), r"unknown key\(s\) \['mass'\]"),
    "missing description": (lambda tmp: tmp / "nope.toml", r"robot description not found: .*nope"),
    "missing URDF": (lambda tmp: tmp / "nope.urdf", r"robot URDF not found: .*nope\.urdf"),
    "missing URDF of a description": (_toml('urdf = "gone.urdf"\n'),
                                      r"robot URDF not found: .*gone\.urdf"),
    "unknown name": (lambda tmp: "husky", r"unknown robot 'husky'; shipped robots: \['husky_ur5',"),
    "bad drive": (_toml(f'urdf = "{shipped_dir() / "husky.urdf"}"\n[drive]\ntype = "tank"\n'),
                  r"\[drive\] type must be one of \['skid', 'differential', 'steered'\]"),
    "omni not a wheel": (_toml(f'urdf = "{shipped_dir() / "husky.urdf"}"\n[wheels]\n'
                               'omni = ["top_plate_link"]\n'),
                         r"\[wheels\] omni \['top_plate_link'\] are not among the wheels"),
    "home of the wrong length": (_toml(HUSKY_ARM + 'home_deg = [10.0, 20.0]\n'),
                                 r"home_deg has 2 angles for the 6 arm joints"),
    "home outside the limits": (_toml(HUSKY_ARM + 'home_deg = [0, 0, 200, 0, 0, 0]\n'),
                                r"home_deg outside the joint limits: ur5_arm_elbow_joint = 200"),
    "stiffness not a number": (_toml('urdf = "x.urdf"\n[wheels]\nnormal_stiffness = "stiff"\n'),
                               r"\[wheels\] normal_stiffness must be a number or a list of "
                               r"numbers, one per wheel \[N/m\], got 'stiff'"),
    "stiffness a boolean": (_toml('urdf = "x.urdf"\n[wheels]\ntraction_stiffness = [1, true]\n'),
                            r"\[wheels\] traction_stiffness must be a number or a list"),
    "negative stiffness": (_toml('urdf = "x.urdf"\n[wheels]\nlateral_stiffness = -1.0\n'),
                           r"\[wheels\] lateral_stiffness must be >= 0 \[N/m\], got -1.0"),
    "zero normal stiffness": (_toml('urdf = "x.urdf"\n[wheels]\nnormal_stiffness = [1e4, 0]\n'),
                              r"\[wheels\] normal_stiffness must be > 0 \[N/m\]"),
    "stiffness misspelt": (_toml('urdf = "x.urdf"\n[wheels]\nnormal_stifness = 1e4\n'),
                           r"unknown key\(s\) \['normal_stifness'\] in \[wheels\]; valid keys: "
                           r"\[.*'normal_stiffness'"),
    "stiffness per wheel of the wrong length": (
        _toml(f'urdf = "{shipped_dir() / "husky.urdf"}"\n[wheels]\n'
              'traction_stiffness = [1e4, 2e4, 3e4]\n'),
        r"\[wheels\] traction_stiffness has 3 values for the 4 wheels \['front_left_wheel'"),
    "hold in the wrong unit": (_toml(f'urdf = "{TIAGO_URDF}"\nhold_deg = {{torso_lift_joint = 3}}'
                                     '\n[arm]\njoints = ["arm_1_joint"]\n'),
                               r"joint 'torso_lift_joint' is prismatic: hold it in hold_m"),
}


@pytest.mark.parametrize("case", list(ERRORS))
def test_clear_errors(tmp_path, case):
    make, message = ERRORS[case]
    with pytest.raises(RobotModelError, match=message):
        load_robot(make(tmp_path), visuals=False)


def test_a_description_holds_joints_and_overrides_wheels(tmp_path):
    path = _write(tmp_path, f'''urdf = "{TIAGO_URDF}"
hold_m = {{torso_lift_joint = 0.2}}
hold_deg = {{head_2_joint = -30.0}}
[arm]
joints = ["arm_1_joint", "arm_2_joint"]
[wheels]
joints = ["wheel_left_joint", "wheel_right_joint"]
casters = ["caster_front_left_2_joint", "caster_back_right_2_link", "caster_back_left_2_link"]
shape = "point"
radius = {{wheel_left_joint = 0.1}}
''', "t.toml")
    robot = load_robot(path, visuals=False)
    assert robot.n_arm == 2 and robot.name == "t" and robot.drive.kind == "differential"
    assert robot.wheels.shapes == ("point",) * 5 and np.all(robot.wheels.radii == 0)
    assert robot.wheels.names[1] == "wheel_left_joint"
    # the torso 0.2 m up: the arm's root (torso_lift_link) too
    np.testing.assert_allclose(robot.arm_mount - TIAGO.arm_mount, [0, 0, 0.2], atol=0.05)
    # point shape: the hubs are the rest contacts, the left wheel's with the given radius
    left = robot.wheels.hubs[1] - robot.wheels.hubs[0]
    full = TIAGO.wheels.hubs[1] - TIAGO.wheels.hubs[0]
    assert left[2] == pytest.approx(full[2] - 0.1 + 0.025, abs=1e-9)


def test_omni_wheels_carry_traction_only(tmp_path):
    """[wheels] omni: those wheels carry T but no L (their rollers are free along the axle)."""
    path = _write(tmp_path, f'urdf = "{shipped_dir() / "husky.urdf"}"\n[wheels]\n'
                  'omni = ["front_left_wheel", "rear_right_wheel"]\n', "o.toml")
    robot = load_robot(path, visuals=False)
    kinds = dict(zip(robot.wheels.names, robot.wheels.kinds, strict=True))
    assert kinds == {"front_left_wheel": "omni", "rear_left_wheel": "wheel",
                     "rear_right_wheel": "omni", "front_right_wheel": "wheel"}
    smap = mm_fac.stability_map(robot, mm_fac.Plane(np.radians(8), np.radians(90)),
                                mm_fac.State(0.0, 0.0, 0.0))  # across the slope, at rest
    u = np.zeros(2)
    lateral = dict(zip(robot.wheels.names, smap.forces.lateral(u), strict=True))
    assert lateral["front_left_wheel"] == lateral["rear_right_wheel"] == 0.0
    assert abs(lateral["rear_left_wheel"]) > 1.0  # the others hold the side load


def test_wheel_stiffness_from_the_description(tmp_path):
    """[wheels] stiffness keys [N/m]: a number for all, a list per wheel; the rest defaulted."""
    husky = f'urdf = "{shipped_dir() / "husky.urdf"}"\n[wheels]\n'
    robot = load_robot(_write(tmp_path, husky + 'normal_stiffness = 3e4\n'
                              'traction_stiffness = [1e4, 2e4, 2e4, 1e4]\n', "k.toml"),
                       visuals=False)
    assert robot.wheels.names[0] == "front_left_wheel"
    np.testing.assert_array_equal(robot.wheels.stiffness,
                                  [[1e4, 3e4, 1.5e4], [2e4, 3e4, 1.5e4], [2e4, 3e4, 1.5e4],
                                   [1e4, 3e4, 1.5e4]])
    default = load_robot(_write(tmp_path, husky, "d.toml"), visuals=False)
    normal = default.total_mass * 9.81 / (4 * 0.01)  # 1 cm of static sag
    np.testing.assert_allclose(default.wheels.stiffness, np.tile([normal, normal, normal / 2],
                                                                 (4, 1)), rtol=1e-12)
    casters = load_robot("tiago", with_arm=False, visuals=False).wheels  # casters: T, L = 0
    is_caster = np.array([k == "caster" for k in casters.kinds])
    assert is_caster.any() and np.all(casters.stiffness[is_caster][:, [0, 2]] == 0.0)
    assert np.all(casters.stiffness[:, 1] > 0)


# ------------------------------------------------------------------ specs written before
OLD_SPECS = [  # as format version 2 wrote them: an arm on a base, not a robot
    {"arm": "z1", "base": None, "held": None, "mount_frame": "arm_mount", "free_joints": None},
    {"arm": None, "base": None, "held": None, "mount_frame": None, "free_joints": None},
]


@pytest.mark.parametrize("old", OLD_SPECS)
def test_a_spec_round_trips_and_old_specs_are_refused(old):
    spec = RobotSpec("paper_z1", True, (0.1, 0.2, 0.0, 0.0, 0.0, 0.0), ("joint2", "joint3"))
    assert RobotSpec.from_dict(spec.as_dict()) == spec
    with pytest.raises(mm_fac.InputError, match="a robot spec needs exactly the keys"):
        RobotSpec.from_dict(old)


def test_a_trajectory_file_of_version_2_is_refused(tmp_path, record_constant, waves, arm_robot):
    """A file written before robots were named (format 2) says its version, not a key error."""
    state = mm_fac.State(0.0, 0.0, 0.3, 0.5, arm_angles=[0.2, -0.4])
    trajectory = record_constant(arm_robot, waves, state, [0.0, 0.0, 0.0, 0.0], [0.1], {},
                                 grid_points=8)
    path = tmp_path / "new.npz"
    trajectory.save(path)
    data = dict(np.load(path, allow_pickle=False))
    meta = json.loads(str(data["metadata"]))
    assert meta["robot"] == {"robot": "paper", "with_arm": True, "held": None,
                             "free_joints": None}
    meta.update(format_version=2, robot={"arm": "paper", "base": None, "held": None,
                                         "mount_frame": "arm_mount", "free_joints": None})
    data["metadata"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "written_before.npz", **data)
    with pytest.raises(mm_fac.errors.TrajectoryFileError,
                       match="format version 2; this mm_fac reads format version 4 only"):
        Trajectory.load(tmp_path / "written_before.npz")
