"""Scenario files: terrain, robot, start, goal, planner settings (``experiments/scenarios/``).

A scenario is a TOML file (see the shipped ones). Degrees appear only in the file (``*_deg``
keys and the arm angles of ``[arm_starts]`` and ``[locked]``); the :class:`Scenario` object
holds SI values.
"""

from __future__ import annotations

import importlib.resources
import math
import pathlib
import tomllib
from dataclasses import dataclass, field, fields, replace
from typing import Any

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot, load_robot
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Terrain
from planners.algorithms.config import PlannerConfig

PLANNER_KEYS = {f.name for f in fields(PlannerConfig)} - {"contact"}
"""``[planner]`` keys of a scenario file: the fields of :class:`PlannerConfig`."""
CONTACT_KEYS = {"contact_model": "name", "rho": "rho", "rcond": "rcond", "inverse": "inverse"}
"""``[planner]`` keys of a scenario file that set the :class:`ContactModel` (key -> field)."""


@dataclass(frozen=True)
class Scenario:
    """One planning problem.

    Attributes
    ----------
    name, description : str
        Identification.
    terrain_spec : str
        Terrain spec (``mm_fac.world.spec.parse_terrain``).
    robot_name : str
        The robot: a shipped name (:func:`mm_fac.robot_names`), a robot description
        (``.toml``) or a URDF path (:func:`mm_fac.load_robot`).
    with_arm : bool
        Whether the robot keeps its arm (``arm = "none"`` in the file: the base alone).
    start : tuple
        ``(x [m], y [m], heading [rad])``.
    goal : tuple
        ``(x [m], y [m])``.
    arm_starts : dict
        Named initial arm configurations [rad] (e.g. the paper's ``X_m0``, ``X_m1``).
    locked_configurations : dict
        Named arm configurations [rad] for the locked-arm sweep (Fig. 14c).
    planner : PlannerConfig
        Planner settings.
    source : str
        File it was read from.
    free_joints : tuple of str or None
        The arm joints whose accelerations are controls (names or 1-based numbers); the others
        are held at the arm start's angles (:meth:`Robot.with_free_joints`). ``None``: all.
        Arm starts and locked configurations give every joint's angle.
    """

    name: str
    description: str
    terrain_spec: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    arm_starts: dict[str, tuple[float, ...]] = field(default_factory=dict)
    locked_configurations: dict[str, tuple[float, ...]] = field(default_factory=dict)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    source: str = ""
    free_joints: tuple[str, ...] | None = None
    robot_name: str = "paper"
    with_arm: bool = True

    def terrain(self) -> Terrain:
        """The scenario's terrain."""
        return parse_terrain(self.terrain_spec)

    def robot(self) -> Robot:
        """The scenario's robot."""
        return load_robot(self.robot_name, with_arm=self.with_arm)

    def arm_angles(self, robot: Robot, arm_start: str | None = None) -> tuple[float, ...]:
        """Every arm joint's start angle [rad]: ``arm_starts[arm_start]``.

        Default: the first arm start, or home without any.
        """
        full = robot.unlocked_robot if robot.held_joints and robot.unlocked_robot else robot
        if not (full.has_free_arm and self.arm_starts):
            return tuple(full.arm_home)
        key = arm_start or next(iter(self.arm_starts))
        if key not in self.arm_starts:
            raise InputError(f"scenario {self.name!r} has no arm start {key!r}; "
                             f"choose from {sorted(self.arm_starts)}")
        angles = self.arm_starts[key]
        if len(angles) != full.n_arm:
            raise InputError(f"scenario {self.name!r}: arm start {key!r} has {len(angles)} "
                             f"angles, the arm {full.n_arm} joints {list(full.arm_joint_names)}")
        return angles

    def start_state(self, robot: Robot, arm_start: str | None = None) -> State:
        """Start state at rest; arm at ``arm_starts[arm_start]`` (default: the first, or home).

        For a selection of free joints (``robot.held_joints``) the state holds the free
        joints' angles only.
        """
        if not robot.has_free_arm:
            return State(*self.start)
        angles = self.arm_angles(robot, arm_start)
        if robot.held_joints and robot.unlocked_robot is not None:
            names = robot.unlocked_robot.arm_joint_names
            angles = tuple(angles[names.index(n)] for n in robot.arm_joint_names)
        return State(*self.start, arm_angles=angles)

    def robot_with_free_joints(self, arm_start: str | None = None, robot: Robot | None = None
                               ) -> Robot:
        """The scenario's robot with its free joints selected.

        The other joints are held at the arm start's angles; ``robot``: :meth:`robot`'s
        result if already loaded.
        """
        robot = self.robot() if robot is None else robot
        if self.free_joints is None or not robot.has_free_arm:
            return robot
        return robot.with_free_joints(self.free_joints, self.arm_angles(robot, arm_start))

    def with_planner(self, **changes: Any) -> Scenario:
        """A copy with planner settings changed (``contact_model``, ``rho``, ``rcond`` too)."""
        contact_changes = {CONTACT_KEYS[k]: changes.pop(k) for k in list(changes)
                           if k in CONTACT_KEYS}
        contact = replace(self.planner.contact, **contact_changes)
        return replace(self, planner=replace(self.planner, contact=contact, **changes))


def scenario_dir() -> pathlib.Path:
    """Folder of the shipped scenario files."""
    return pathlib.Path(str(importlib.resources.files("planners.experiments.scenarios")))


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in scenario_dir().glob("*.toml"))


def _angles(name: str, values: Any) -> tuple[float, ...]:
    try:
        return tuple(math.radians(float(v)) for v in values)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a list of numbers [deg], got {values!r}") from None


def _robot(data: dict[str, Any], path: pathlib.Path) -> tuple[str, bool]:
    """``robot`` (a name, or a path relative to the scenario file) and ``arm = "none"``.

    A file that names no robot has the paper's base alone (as before robots were named);
    one that names a robot has its arm unless ``arm = "none"``.
    """
    robot = data.get("robot", "paper")
    arm = data.get("arm", "free" if "robot" in data else "none")
    if not isinstance(robot, str) or not robot:
        raise InputError(f"scenario file {path}: robot must be a robot name or a path, got "
                         f"{robot!r}")
    if arm not in ("free", "none"):
        raise InputError(f"scenario file {path}: arm must be 'free' (the robot's arm, the "
                         f"default) or 'none' (the base alone), got {arm!r}; name the robot "
                         "with robot = NAME|PATH (e.g. robot = \"paper_z1\")")
    if robot.endswith((".toml", ".urdf")) and not pathlib.Path(robot).is_absolute():
        robot = str((path.parent / robot).resolve())
    return robot, arm == "free"


def load_scenario(name_or_path: str | pathlib.Path) -> Scenario:
    """Read a shipped scenario by name, or a scenario file by path."""
    text = str(name_or_path)
    path = pathlib.Path(text)
    if not path.suffix:
        path = scenario_dir() / f"{text}.toml"
        if not path.is_file():
            raise InputError(f"unknown scenario {text!r}; shipped: {list_scenarios()}, "
                             "or give a .toml path")
    if not path.is_file():
        raise InputError(f"no scenario file at {path}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"scenario file {path} is not valid TOML: {error}") from None
    try:
        start, goal = data["start"], data["goal"]
        start_pose = (float(start["x"]), float(start["y"]), math.radians(float(start.get(
            "heading_deg", 0.0))))
        goal_xy = (float(goal["x"]), float(goal["y"]))
        terrain_spec = str(data["terrain"])
    except (KeyError, TypeError, ValueError) as error:
        raise InputError(f"scenario file {path} needs terrain, start.x/y[/heading_deg] and "
                         f"goal.x/y: {error!r}") from None
    robot_name, with_arm = _robot(data, path)
    free_joints = data.get("free_joints")
    if free_joints is not None and not (isinstance(free_joints, list) and all(
            isinstance(j, str | int) and not isinstance(j, bool) for j in free_joints)):
        raise InputError(f"scenario file {path}: free_joints must be a list of joint names or "
                         f"1-based numbers, got {free_joints!r}")
    planner_table = dict(data.get("planner", {}))
    unknown = set(planner_table) - PLANNER_KEYS - set(CONTACT_KEYS)
    if unknown:
        raise InputError(f"scenario file {path}: unknown [planner] keys {sorted(unknown)}; "
                         f"allowed {sorted(PLANNER_KEYS | set(CONTACT_KEYS))}")
    contact = ContactModel(**{CONTACT_KEYS[k]: planner_table.pop(k) for k in list(planner_table)
                              if k in CONTACT_KEYS})
    planner = PlannerConfig(contact=contact, **planner_table)
    return Scenario(
        name=str(data.get("name", path.stem)), description=str(data.get("description", "")),
        terrain_spec=terrain_spec, robot_name=robot_name, with_arm=with_arm,
        start=start_pose, goal=goal_xy,
        arm_starts={k: _angles(f"arm_starts.{k}", v)
                    for k, v in data.get("arm_starts", {}).items()},
        locked_configurations={k: _angles(f"locked.{k}", v)
                               for k, v in data.get("locked", {}).items()},
        planner=planner, source=str(path),
        free_joints=None if free_joints is None else tuple(str(j) for j in free_joints),
    )
