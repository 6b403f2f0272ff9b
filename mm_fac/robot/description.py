"""Robot descriptions: which URDF, which arm, which wheels and drive (a small TOML file).

A description names the files and the choices a URDF does not make; everything else (masses,
frames, wheel radii, joint limits) is read from the URDFs. Its format is documented in the
``README.md`` of the package ``mm_fac.urdf``, which ships one description per robot name
(:func:`robot_names`). :func:`find_description` turns what a user passes to
:func:`mm_fac.robot.model.load_robot` (a name, a description file or a URDF file) into a
:class:`RobotDescription`; a URDF file alone is a description with every choice left to the
rules of :mod:`mm_fac.robot.parts`.

Units: lengths [m] (``xyz``, ``radius``, ``track``, ``hold_m``), stiffness [N/m]
(``normal_stiffness``, ``lateral_stiffness``, ``traction_stiffness``), angles [rad] (``rpy``) or
[deg] in keys ending ``_deg``, speeds [m/s] (``max_wheel_speed``, ``max_speed``) and [rad/s]
(``max_heading_rate``) or [deg/s] (``max_heading_rate_deg``).
"""

from __future__ import annotations

import math
import os
import pathlib
import tomllib
from dataclasses import dataclass, field
from typing import Any, Final

from mm_fac.errors import RobotModelError
from mm_fac.robot.drive import DRIVES
from mm_fac.robot.urdf import ERD_PREFIX, resolve_file, shipped_dir
from mm_fac.robot.wheels import SHAPES

__all__ = [
    "ARM_URDFS",
    "STIFFNESS_KEYS",
    "ArmDescription",
    "DriveDescription",
    "RobotDescription",
    "WheelsDescription",
    "find_description",
    "robot_names",
]

ARM_URDFS: Final[dict[str, tuple[str, tuple[str, ...]]]] = {
    "paper": ("paper_arm.urdf", ()),
    "z1": ("erd:z1_description/urdf/z1.urdf", ("jointGripper",)),
    "ur5": ("erd:ur_description/urdf/ur5_robot.urdf", ()),
    "panda": ("erd:panda_description/urdf/panda.urdf",
              ("panda_finger_joint1", "panda_finger_joint2")),
    "asr_twodof": ("erd:asr_twodof_description/urdf/TwoDofs.urdf", ()),
}
"""Arms a description's ``[arm] urdf`` may name: URDF (relative to ``mm_fac.urdf``, or
``erd:`` in example-robot-data) and the joints held at 0 (grippers, fingers)."""

_TOP_KEYS: Final = {"name", "urdf", "hold_deg", "hold_m", "arm", "wheels", "drive"}
_ARM_KEYS: Final = {"urdf", "mount", "xyz", "rpy", "rpy_deg", "lock", "prefix", "joints",
                    "home_deg"}
STIFFNESS_KEYS: Final = ("traction_stiffness", "normal_stiffness", "lateral_stiffness")
"""The ``[wheels]`` keys of the contact stiffness [N/m], in ``(T, N, L)`` order."""
_WHEEL_KEYS: Final = {"joints", "links", "casters", "omni", "shape", "radius", "static_sag",
                      *STIFFNESS_KEYS}
_DRIVE_KEYS: Final = {"type", "track", "max_wheel_speed", "max_speed", "max_reverse_speed",
                      "max_heading_rate",
                      "max_heading_rate_deg", "reverse", "source"}


@dataclass(frozen=True)
class ArmDescription:
    """The ``[arm]`` table: an arm URDF appended at a mount, or a one-file robot's chain.

    Attributes
    ----------
    urdf : str or None
        The arm URDF (a reference as :func:`~mm_fac.robot.urdf.resolve_file` reads it);
        ``None``: the arm is inside the robot's URDF (``joints``).
    name : str or None
        The arm's name when ``urdf`` named one of :data:`ARM_URDFS`.
    mount : str or None
        Frame of the robot URDF the arm's root is attached to.
    xyz : tuple of float
        Position of the arm root in the mount frame [m].
    rpy : tuple of float
        Orientation of the arm root in the mount frame, URDF roll-pitch-yaw [rad].
    lock : tuple of str
        Joints of the arm URDF held at 0 (grippers).
    prefix : str
        Prepended to every joint, frame and geometry name of the arm URDF (two URDFs may
        both name a link ``base_link``).
    joints : tuple of str or None
        A one-file robot's arm chain; ``None``: found by the rule of
        :func:`mm_fac.robot.parts.find_arm_chain`; ``()``: no arm.
    home : tuple of float or None
        The arm's home configuration [rad] (``home_deg`` in the file, one angle per arm
        joint in chain order): where a state's arm sits by default and the configuration
        normalised FAC is measured against; ``None``: every joint at 0 (clipped into its
        limits).
    """

    urdf: str | None = None
    name: str | None = None
    mount: str | None = None
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lock: tuple[str, ...] = ()
    prefix: str = ""
    joints: tuple[str, ...] | None = None
    home: tuple[float, ...] | None = None

    @property
    def appended(self) -> bool:
        """Whether the arm comes from a URDF of its own (appended at :attr:`mount`)."""
        return self.urdf is not None


@dataclass(frozen=True)
class WheelsDescription:
    """The ``[wheels]`` table; every field optional (found from the URDF when absent).

    Attributes
    ----------
    joints : tuple of str or None
        The wheel joints; ``None``: found (:func:`mm_fac.robot.parts.find_wheels`).
    links : tuple of str
        Wheels on fixed joints, by link.
    casters : tuple of str
        Passive casters (links, or joints whose child is one): normal force only.
    omni : tuple of str
        Wheels (joints or links, among the wheels) that are omni wheels: rollers free along
        the axle, so traction only, no side force.
    shape : str or None
        One of :data:`~mm_fac.robot.wheels.SHAPES` for every wheel and caster; ``None``: from
        each one's collision geometry.
    radius : float or dict of str to float or None
        Rim radius [m], for all, or per wheel (joint or link name); overrides the geometry.
    normal_stiffness, lateral_stiffness, traction_stiffness : float or tuple of float or None
        Contact spring stiffness [N/m] along the normal, the side and the traction direction
        (:attr:`mm_fac.robot.wheels.Wheels.stiffness`): one number for every contact, or one per
        contact in the robot's wheel order (counter-clockwise from the front, as
        ``Wheels.names``). ``None``: the defaults of
        :func:`mm_fac.robot.wheels.default_stiffness` (normal ``m g / (n * 0.01 m)``, ``m`` the
        robot's total mass; lateral 0.5 x normal; traction the normal's value on every
        contact that carries traction). Normal > 0, the others >= 0.
    static_sag : float or None
        The default normal stiffness as a sag [m]: ``m g / (n * static_sag)`` (the robot's
        weight, as loaded, sinks its ``n`` equal springs by ``static_sag``); ``None``: 0.01 m.
        A robot with a suspension that keeps its wheels on twisted ground (the paper's base)
        sags more. Not with ``normal_stiffness``.
    """

    joints: tuple[str, ...] | None = None
    links: tuple[str, ...] = ()
    casters: tuple[str, ...] = ()
    omni: tuple[str, ...] = ()
    shape: str | None = None
    radius: float | dict[str, float] | None = None
    normal_stiffness: float | tuple[float, ...] | None = None
    lateral_stiffness: float | tuple[float, ...] | None = None
    traction_stiffness: float | tuple[float, ...] | None = None
    static_sag: float | None = None

    def radius_of(self, *names: str | None) -> float | None:
        """The radius given for a wheel known by any of ``names`` (joint, link) [m]."""
        if isinstance(self.radius, dict):
            return next((self.radius[n] for n in names if n in self.radius), None)
        return self.radius


@dataclass(frozen=True)
class DriveDescription:
    """The ``[drive]`` table (:class:`~mm_fac.robot.drive.Drive`); every field optional.

    Attributes
    ----------
    type : str or None
        One of :data:`~mm_fac.robot.drive.DRIVES`; ``None``: ``differential`` with casters,
        else ``skid``.
    track : float or None
        [m]; default the lateral distance between the driven wheels.
    max_wheel_speed : float or None
        Rim speed [m/s]; default from the wheel joints' ``<limit velocity>`` x radius.
    max_speed : float or None
        [m/s].
    max_reverse_speed : float or None
        Backward speed limit [m/s], when lower than ``max_speed``.
    max_heading_rate : float or None
        [rad/s] (``max_heading_rate_deg`` in the file: [deg/s]).
    reverse : bool
        Whether the base drives backwards.
    source : str or None
        Where the file's numbers come from (recorded in ``Drive.sources``).
    """

    type: str | None = None
    track: float | None = None
    max_wheel_speed: float | None = None
    max_speed: float | None = None
    max_reverse_speed: float | None = None
    max_heading_rate: float | None = None
    reverse: bool = True
    source: str | None = None


@dataclass(frozen=True)
class RobotDescription:
    """What :func:`mm_fac.robot.model.load_robot` builds a robot from.

    Attributes
    ----------
    name : str
        The robot's name.
    urdf : str
        The robot URDF (a base, or a whole mobile manipulator), as written.
    folder : pathlib.Path or None
        What a relative ``urdf`` is relative to (the description's folder).
    arm : ArmDescription or None
        ``None``: no ``[arm]`` table (a one-file robot's arm is found by rule).
    wheels : WheelsDescription
    drive : DriveDescription
    hold : dict of str to (float, str)
        Joints held away from 0: value [rad] with ``"hold_deg"`` (the file's key, in [deg]),
        or [m] with ``"hold_m"``.
    path : pathlib.Path or None
        The description file; ``None`` for a URDF loaded alone.
    """

    name: str
    urdf: str
    folder: pathlib.Path | None = None
    arm: ArmDescription | None = None
    wheels: WheelsDescription = field(default_factory=WheelsDescription)
    drive: DriveDescription = field(default_factory=DriveDescription)
    hold: dict[str, tuple[float, str]] = field(default_factory=dict)
    path: pathlib.Path | None = None

    def urdf_file(self) -> tuple[pathlib.Path, list[str]]:
        """The robot URDF and the package dirs of its meshes."""
        return resolve_file(self.urdf, self.folder)

    def arm_file(self) -> tuple[pathlib.Path, list[str]]:
        """The appended arm's URDF and the package dirs of its meshes."""
        if self.arm is None or self.arm.urdf is None:
            raise RobotModelError(f"robot {self.name!r} has no arm URDF of its own")
        folder = shipped_dir() if self.arm.name is not None else self.folder
        return resolve_file(self.arm.urdf, folder)

    @classmethod
    def from_urdf(cls, path: pathlib.Path) -> RobotDescription:
        """A URDF alone: every choice by rule."""
        return cls(name=path.stem, urdf=str(path.resolve()))

    @classmethod
    def from_toml(cls, path: pathlib.Path) -> RobotDescription:
        """Read a description file.

        Raises
        ------
        RobotModelError
            Missing file, bad TOML, unknown keys, wrong types or units.
        """
        if not path.is_file():
            raise RobotModelError(f"robot description not found: {path}")
        try:
            data = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise RobotModelError(f"robot description {path} is not valid TOML: {exc}") from exc
        where = str(path)
        _known(data, _TOP_KEYS, where, "the top level")
        if "urdf" not in data:
            raise RobotModelError(f"robot description {where} lacks the key urdf (the robot's "
                                  "URDF file)")
        hold = {k: (math.radians(v), "hold_deg")
                for k, v in _numbers(data, "hold_deg", where).items()}
        for joint, value in _numbers(data, "hold_m", where).items():
            if joint in hold:
                raise RobotModelError(f"robot description {where}: joint {joint!r} in both "
                                      "hold_deg and hold_m")
            hold[joint] = (value, "hold_m")
        return cls(name=_string(data, "name", where) or path.stem,
                   urdf=_string(data, "urdf", where) or "", folder=path.parent.resolve(),
                   arm=_arm(data.get("arm"), where), wheels=_wheels(data.get("wheels"), where),
                   drive=_drive(data.get("drive"), where), hold=hold, path=path.resolve())


def robot_names() -> tuple[str, ...]:
    """The shipped robot names: the description files of the package ``mm_fac.urdf``."""
    return tuple(sorted(p.stem for p in shipped_dir().glob("*.toml")))


def _looks_like_path(robot: str) -> bool:
    return ("/" in robot or "\\" in robot or robot.endswith((".urdf", ".toml", ".xml"))
            or robot.startswith(("~", ".")))


def find_description(robot: str | os.PathLike[str]) -> tuple[RobotDescription, str]:
    """The description of a robot NAME or PATH, and how a spec names it again.

    Returns the description and the name (shipped robots) or absolute path (files) that
    :class:`mm_fac.robot.model.RobotSpec` records.

    Raises
    ------
    RobotModelError
        An unknown name (the message lists the shipped ones), a missing or bad file.
    """
    if isinstance(robot, os.PathLike) or _looks_like_path(str(robot)):
        path = pathlib.Path(robot).expanduser()
        if path.suffix == ".toml":
            return RobotDescription.from_toml(path), str(path.resolve())
        if not path.is_file():
            raise RobotModelError(f"robot URDF not found: {path}")
        return RobotDescription.from_urdf(path), str(path.resolve())
    name = str(robot)
    file = shipped_dir() / f"{name}.toml"
    if not name or not file.is_file():
        raise RobotModelError(f"unknown robot {name!r}; shipped robots: {list(robot_names())}, "
                              "or a path to a URDF or a robot description (.toml)")
    return RobotDescription.from_toml(file), name


# ----------------------------------------------------------------------------------------------
# reading the tables


def _known(table: dict[str, Any], keys: set[str], where: str, what: str) -> None:
    unknown = sorted(set(table) - keys)
    if unknown:
        raise RobotModelError(f"robot description {where}: unknown key(s) {unknown} in {what};"
                              f" valid keys: {sorted(keys)}")


def _table(value: object, where: str, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise RobotModelError(f"robot description {where}: {what} must be a table, got "
                              f"{value!r}")
    return value


def _string(table: dict[str, Any], key: str, where: str) -> str | None:
    value = table.get(key)
    if value is not None and not isinstance(value, str):
        raise RobotModelError(f"robot description {where}: {key} must be a string, got "
                              f"{value!r}")
    return value


def _strings(table: dict[str, Any], key: str, where: str) -> tuple[str, ...] | None:
    value = table.get(key)
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise RobotModelError(f"robot description {where}: {key} must be a list of names, got "
                              f"{value!r}")
    return tuple(value)


def _number(table: dict[str, Any], key: str, where: str, positive: bool = False
            ) -> float | None:
    value = table.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RobotModelError(f"robot description {where}: {key} must be a number, got "
                              f"{value!r}")
    if positive and not value > 0:
        raise RobotModelError(f"robot description {where}: {key} must be > 0, got {value!r}")
    return float(value)


def _numbers(table: dict[str, Any], key: str, where: str) -> dict[str, float]:
    value = table.get(key, {})
    values = _table(value, where, key)
    return {str(k): _number(values, k, where) or 0.0 for k in values}


def _vector(table: dict[str, Any], key: str, where: str) -> tuple[float, float, float] | None:
    value = table.get(key)
    if value is None:
        return None
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        raise RobotModelError(f"robot description {where}: {key} must be 3 numbers, got "
                              f"{value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def _arm(value: object, where: str) -> ArmDescription | None:
    if value is None:
        return None
    table = _table(value, where, "[arm]")
    _known(table, _ARM_KEYS, where, "[arm]")
    urdf, joints = _string(table, "urdf", where), _strings(table, "joints", where)
    if urdf is not None and joints is not None:
        raise RobotModelError(f"robot description {where}: [arm] has both urdf (an arm "
                              "appended at a mount) and joints (a chain of the robot URDF); "
                              "give one")
    appended_only = sorted(k for k in ("mount", "xyz", "rpy", "rpy_deg", "lock", "prefix")
                           if k in table)
    if urdf is None and appended_only:
        raise RobotModelError(f"robot description {where}: [arm] keys {appended_only} need "
                              "[arm] urdf (the arm's own URDF)")
    home = _home(table, where)
    if urdf is None:
        return ArmDescription(joints=joints if joints is not None else None, home=home)
    mount = _string(table, "mount", where)
    if mount is None:
        raise RobotModelError(f"robot description {where}: [arm] urdf needs mount (the frame "
                              "of the robot URDF the arm is attached to)")
    if "rpy" in table and "rpy_deg" in table:
        raise RobotModelError(f"robot description {where}: [arm] has rpy [rad] and rpy_deg "
                              "[deg]; give one")
    rpy = _vector(table, "rpy", where)
    if rpy is None:
        deg = _vector(table, "rpy_deg", where) or (0.0, 0.0, 0.0)
        rpy = (math.radians(deg[0]), math.radians(deg[1]), math.radians(deg[2]))
    name, lock = None, _strings(table, "lock", where)
    if urdf in ARM_URDFS:
        name, (urdf, default_lock) = urdf, ARM_URDFS[urdf]
        lock = default_lock if lock is None else lock
    elif not (_looks_like_path(urdf) or urdf.startswith(ERD_PREFIX)):
        raise RobotModelError(f"robot description {where}: unknown arm {urdf!r} in [arm] urdf;"
                              f" arm names: {list(ARM_URDFS)}, or a path to an arm URDF")
    return ArmDescription(urdf=urdf, name=name, mount=mount,
                          xyz=_vector(table, "xyz", where) or (0.0, 0.0, 0.0), rpy=rpy,
                          lock=lock or (), prefix=_string(table, "prefix", where) or "",
                          home=home)


def _home(table: dict[str, Any], where: str) -> tuple[float, ...] | None:
    """``[arm] home_deg``: a list of angles [deg] -> [rad]."""
    value = table.get("home_deg")
    if value is None:
        return None
    if not (isinstance(value, list) and value and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value)):
        raise RobotModelError(f"robot description {where}: [arm] home_deg must be a list of "
                              f"finite angles [deg], one per arm joint, got {value!r}")
    return tuple(math.radians(float(v)) for v in value)


def _wheels(value: object, where: str) -> WheelsDescription:
    if value is None:
        return WheelsDescription()
    table = _table(value, where, "[wheels]")
    _known(table, _WHEEL_KEYS, where, "[wheels]")
    shape = _string(table, "shape", where)
    if shape is not None and shape not in SHAPES:
        raise RobotModelError(f"robot description {where}: [wheels] shape must be one of "
                              f"{list(SHAPES)}, got {shape!r}")
    radius: float | dict[str, float] | None
    if isinstance(table.get("radius"), dict):
        radius = {k: _number(table["radius"], k, where, positive=True) or 0.0
                  for k in table["radius"]}
    else:
        radius = _number(table, "radius", where, positive=True)
    return WheelsDescription(joints=_strings(table, "joints", where),
                             links=_strings(table, "links", where) or (),
                             casters=_strings(table, "casters", where) or (),
                             omni=_strings(table, "omni", where) or (), shape=shape,
                             radius=radius,
                             static_sag=_sag(table, where),
                             **{key: _stiffness(table, key, where) for key in STIFFNESS_KEYS})


def _sag(table: dict[str, Any], where: str) -> float | None:
    """``[wheels] static_sag`` [m]: a number > 0, never beside ``normal_stiffness``."""
    value = table.get("static_sag")
    if value is None:
        return None
    if (isinstance(value, bool) or not isinstance(value, int | float)
            or not math.isfinite(value) or value <= 0):
        raise RobotModelError(f"robot description {where}: [wheels] static_sag must be a "
                              f"number > 0 [m], got {value!r}")
    if table.get("normal_stiffness") is not None:
        raise RobotModelError(f"robot description {where}: [wheels] gives both static_sag and "
                              "normal_stiffness; give one")
    return float(value)


def _stiffness(table: dict[str, Any], key: str, where: str
               ) -> float | tuple[float, ...] | None:
    """A ``[wheels]`` stiffness [N/m]: a number, or a non-empty list of numbers (one a wheel).

    Finite; ``normal_stiffness`` > 0, the others >= 0.
    """
    value = table.get(key)
    if value is None:
        return None
    values = value if isinstance(value, list) else [value]
    positive = key == "normal_stiffness"
    if not values or not all(isinstance(v, int | float) and not isinstance(v, bool)
                             and math.isfinite(v) for v in values):
        raise RobotModelError(f"robot description {where}: [wheels] {key} must be a number or a "
                              f"list of numbers, one per wheel [N/m], got {value!r}")
    if not all(v > 0 if positive else v >= 0 for v in values):
        raise RobotModelError(f"robot description {where}: [wheels] {key} must be "
                              f"{'> 0' if positive else '>= 0'} [N/m], got {value!r}")
    floats = tuple(float(v) for v in values)
    return floats if isinstance(value, list) else floats[0]


def _drive(value: object, where: str) -> DriveDescription:
    if value is None:
        return DriveDescription()
    table = _table(value, where, "[drive]")
    _known(table, _DRIVE_KEYS, where, "[drive]")
    kind = _string(table, "type", where)
    if kind is not None and kind not in DRIVES:
        raise RobotModelError(f"robot description {where}: [drive] type must be one of "
                              f"{list(DRIVES)}, got {kind!r}")
    if "max_heading_rate" in table and "max_heading_rate_deg" in table:
        raise RobotModelError(f"robot description {where}: [drive] has max_heading_rate "
                              "[rad/s] and max_heading_rate_deg [deg/s]; give one")
    rate = _number(table, "max_heading_rate", where, positive=True)
    rate_deg = _number(table, "max_heading_rate_deg", where, positive=True)
    reverse = table.get("reverse", True)
    if not isinstance(reverse, bool):
        raise RobotModelError(f"robot description {where}: [drive] reverse must be true or "
                              f"false, got {reverse!r}")
    return DriveDescription(
        type=kind, track=_number(table, "track", where, positive=True),
        max_wheel_speed=_number(table, "max_wheel_speed", where, positive=True),
        max_speed=_number(table, "max_speed", where, positive=True),
        max_reverse_speed=_number(table, "max_reverse_speed", where, positive=True),
        max_heading_rate=rate if rate_deg is None else math.radians(rate_deg),
        reverse=reverse, source=_string(table, "source", where))
