"""Robot models: URDF -> Pinocchio, wheel contact geometry and arm composition.

The URDFs in the package ``mm_fac.urdf`` are the single source of truth for every number of
the "paper" robot (Singh & Krishna 2015, section 6; see mm_fac.conventions). This module
reads them; it never repeats them.

Frames
------
``B`` is the base frame: origin at the chassis centre of mass, x forward, y left, z up. Every
model built here has a free-flyer root joint placed at ``B`` (``q[:7]`` = position and
quaternion ``(x, y, z, qx, qy, qz, qw)`` of ``B`` in the world), followed by the arm joints.
With the free flyer at identity (see :meth:`Robot.configuration`) world coordinates are ``B``
coordinates.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import importlib.resources
import pathlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import pinocchio as pin

from mm_fac.conventions import WHEEL_NAMES
from mm_fac.errors import InputError, RobotModelError
from mm_fac.robot.drive import Drive
from mm_fac.robot.wheels import Wheels

__all__ = [
    "ARM_NAMES",
    "arm_joint_count",
    "RobotSpec",
    "WHEEL_CONTACT_FRAMES",
    "Robot",
    "load_base",
    "load_robot",
    "urdf_path",
]

WHEEL_CONTACT_FRAMES: tuple[str, ...] = tuple(f"wheel_{n}_contact" for n in WHEEL_NAMES)
"""Names of the base URDF's wheel contact frames, in ``mm_fac.conventions.WHEEL_NAMES`` order."""

_DEFAULT_BASE: Final = "paper_base"
_PAPER_ARM: Final = "paper_arm"
_COM_TOL: Final = 1e-9  # m, tolerance on "chassis link origin = chassis CoM"

# Arms shipped by example-robot-data: URDF relative to its ``robots/`` folder, and the joints
# locked at 0 (grippers / fingers), so that the arm keeps only its arm joints.
_ERD_ARMS: Final[dict[str, tuple[str, tuple[str, ...]]]] = {
    "z1": ("z1_description/urdf/z1.urdf", ("jointGripper",)),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", ()),
    "asr_twodof": ("asr_twodof_description/urdf/TwoDofs.urdf", ()),
    "panda": (
        "panda_description/urdf/panda.urdf",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
}

ARM_NAMES: tuple[str, ...] = ("paper", *_ERD_ARMS)
"""Arm names :func:`load_robot` accepts (besides ``None``/``"none"`` and a URDF path)."""


def _readonly(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class RobotSpec:
    """How to rebuild a robot: the arguments of :func:`load_robot` and the held arm angles.

    Attributes
    ----------
    arm : str or None
        The ``arm`` of :func:`load_robot` (``"paper"``, an example-robot-data name, or an
        absolute URDF path) or ``None`` for the base alone.
    base : str or None
        Absolute base URDF path, ``None`` for the shipped ``paper_base.urdf``.
    held : tuple of float or None
        Arm joint angles [rad] the arm is locked at (:meth:`Robot.locked`), ``None`` if free.
        With ``free_joints``, the angles of every arm joint, the held ones at theirs.
    mount_frame : str or None
        Base frame the arm is mounted at (``None``: a base loaded without one).
    free_joints : tuple of str or None
        The arm joints whose accelerations are controls (:meth:`Robot.with_free_joints`);
        ``None``: all of them (or none, when ``held`` locks the arm).
    """

    arm: str | None = None
    base: str | None = None
    held: tuple[float, ...] | None = None
    mount_frame: str | None = "arm_mount"
    free_joints: tuple[str, ...] | None = None

    @property
    def arm_mode(self) -> str:
        """``"none"`` (no arm), ``"free"`` (arm accelerations are controls) or ``"locked"``."""
        if self.arm is None:
            return "none"
        return "free" if self.held is None or self.free_joints else "locked"

    def load(self) -> Robot:
        """Build the robot this spec describes."""
        if self.arm is None:
            return load_base(self.base, mount_frame=self.mount_frame)
        robot = load_robot(self.arm, self.base, mount_frame=self.mount_frame or "arm_mount")
        if self.free_joints is not None:
            return robot.with_free_joints(self.free_joints, self.held)
        return robot if self.held is None else robot.locked(self.held)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {"arm": self.arm, "base": self.base,
                "held": None if self.held is None else list(self.held),
                "mount_frame": self.mount_frame,
                "free_joints": None if self.free_joints is None else list(self.free_joints)}

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> RobotSpec:
        """Inverse of :meth:`as_dict`: exactly the keys it writes (else :class:`InputError`)."""
        keys = {"arm", "base", "held", "mount_frame", "free_joints"}
        if not isinstance(data, dict) or set(data) != keys:
            got = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise InputError(f"a robot spec needs exactly the keys {sorted(keys)}, got {got}")
        arm, base, held = data["arm"], data["base"], data["held"]
        mount, free = data["mount_frame"], data["free_joints"]
        return cls(None if arm is None else str(arm),
                   None if base is None else str(base),
                   None if held is None else tuple(float(a) for a in held),  # type: ignore[union-attr]
                   None if mount is None else str(mount),
                   None if free is None else tuple(str(n) for n in free))  # type: ignore[union-attr]


def _absolute(path: str | pathlib.Path | None) -> str | None:
    return None if path is None else str(pathlib.Path(path).resolve())


@dataclass(frozen=True, eq=False)
class Robot:
    """A wheeled base, optionally with an arm, as a Pinocchio model plus wheel geometry.

    Attributes
    ----------
    name : str
        Model name (``"<base>+<arm>"`` when an arm is attached).
    model : pinocchio.Model
        Free-flyer root joint at the chassis centre of mass (frame ``B``), then the arm joints:
        ``nq = 7 + n_arm``, ``nv = 6 + n_arm``.
    visual_model : pinocchio.GeometryModel
        Visual geometry; empty for parts whose meshes could not be resolved.
    base_mass : float
        Mass of the rigid base (the chassis; wheels are massless) [kg].
    base_inertia : numpy.ndarray
        (3, 3) rotational inertia of the base about the chassis centre of mass, in ``B``
        [kg m^2].
    wheels : Wheels
        The ground contacts (:class:`~mm_fac.robot.wheels.Wheels`): names, hubs in ``B``
        from the chassis centre of mass [m], radii, axes, shapes, what each carries; in the
        robot's wheel order (counter-clockwise seen from above).
    drive : Drive
        Drive type and speed limits (:class:`~mm_fac.robot.drive.Drive`).
    arm_mount : numpy.ndarray
        (3,) position of the arm mount frame in ``B`` [m].
    arm_joint_names : tuple of str
        Arm joints in configuration order (empty without an arm).
    arm_lower, arm_upper : numpy.ndarray
        (n_arm,) joint position limits [rad] (or [m] for prismatic joints).
    arm_velocity_limit : numpy.ndarray
        (n_arm,) joint velocity limits [rad/s].
    arm_home : numpy.ndarray
        (n_arm,) home configuration [rad]: zeros (see mm_fac.conventions), each clipped into
        its joint's limits (the panda's joint 4 only goes up to -0.07 rad).
    urdf_paths : tuple of str
        The URDF files the model was built from: base first, then the arm if any.
    arm_model : pinocchio.Model or None
        The arm alone, fixed base at its root (after locking gripper joints), as appended to
        the base; ``None`` without an arm. Used for the arm's reaction wrench (eq. 37-38).
    held_arm_angles : numpy.ndarray
        Angles [rad] of the arm's joints when the arm is locked (:meth:`locked`): the arm is
        then part of the rigid body, ``n_arm == 0``, and ``arm_model`` still describes it.
        Empty for a free arm or no arm.
    spec : RobotSpec
        How to rebuild this robot (:meth:`RobotSpec.load`), recorded in trajectories.
    unlocked_robot : Robot or None
        For a locked arm or a selection of free joints, the robot it was made from, every arm
        joint free; ``None`` for a robot that is not locked (a free arm or no arm).
    held_joints : tuple of (str, float)
        Arm joints held at an angle [rad] while the others are free
        (:meth:`with_free_joints`); empty otherwise.
    """

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel
    base_mass: float
    base_inertia: np.ndarray
    wheels: Wheels
    drive: Drive
    arm_mount: np.ndarray
    arm_joint_names: tuple[str, ...]
    arm_lower: np.ndarray
    arm_upper: np.ndarray
    arm_velocity_limit: np.ndarray
    arm_home: np.ndarray
    urdf_paths: tuple[str, ...]
    arm_model: pin.Model | None = None
    held_arm_angles: np.ndarray = dataclasses.field(default_factory=lambda: _readonly([]))
    spec: RobotSpec = dataclasses.field(default_factory=RobotSpec)
    unlocked_robot: Robot | None = None
    held_joints: tuple[tuple[str, float], ...] = ()

    @property
    def n_arm(self) -> int:
        """Number of arm joints (each one degree of freedom)."""
        return len(self.arm_joint_names)

    @property
    def has_free_arm(self) -> bool:
        """Whether arm joints are free: their accelerations are controls (``n_arm > 0``)."""
        return self.n_arm > 0

    @property
    def carries_arm(self) -> bool:
        """Whether an arm is mounted at all: free, partly held or locked."""
        return self.arm_model is not None

    @property
    def arm_mode(self) -> str:
        """``"none"`` (no arm), ``"free"`` (arm accelerations are controls) or ``"locked"``."""
        if self.is_locked:
            return "locked"
        return "free" if self.has_free_arm else "none"

    @property
    def is_locked(self) -> bool:
        """Whether this is an arm held rigidly at :attr:`held_arm_angles` (:meth:`locked`)."""
        return self.held_arm_angles.size > 0

    @property
    def total_mass(self) -> float:
        """Total mass of base and arm [kg]."""
        return float(pin.computeTotalMass(self.model))

    def arm_q_indices(self) -> np.ndarray:
        """Indices of the arm joints in the Pinocchio configuration ``q``, in joint order."""
        return np.array(
            [self.model.joints[self.model.getJointId(n)].idx_q for n in self.arm_joint_names],
            dtype=int,
        )

    def configuration(self, arm_angles: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration with the chassis at the identity pose (``W = B``).

        Parameters
        ----------
        arm_angles : array_like, optional
            (n_arm,) arm joint positions [rad]; ``None`` means :attr:`arm_home`.

        Returns
        -------
        numpy.ndarray
            (nq,) configuration: free flyer at the origin with identity orientation, then the
            arm joints.
        """
        q = pin.neutral(self.model)
        q[:7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        angles = self.arm_home if arm_angles is None else np.asarray(arm_angles, dtype=float)
        if angles.shape != (self.n_arm,):
            raise InputError(
                f"arm_angles must have shape ({self.n_arm},) for robot {self.name!r}, "
                f"got {angles.shape}"
            )
        if not np.all(np.isfinite(angles)):
            raise InputError(f"arm_angles must be finite, got {angles}")
        q[self.arm_q_indices()] = angles
        return q

    def com(self, arm_angles: np.ndarray | None = None) -> np.ndarray:
        """Total centre of mass in ``B`` [m] for the given arm joint positions.

        Parameters
        ----------
        arm_angles : array_like, optional
            (n_arm,) arm joint positions [rad]; ``None`` means :attr:`arm_home`.

        Returns
        -------
        numpy.ndarray
            (3,) centre of mass of base and arm, in ``B``, from the chassis centre of mass.
        """
        data = _scratch_data(self.model)
        return np.array(pin.centerOfMass(self.model, data, self.configuration(arm_angles)))

    def without_arm(self) -> Robot:
        """The same base without the arm (reloaded from :attr:`urdf_paths` ``[0]``)."""
        if self.arm_model is None:
            return self
        base = load_base(self.urdf_paths[0], mount_frame=None)
        return dataclasses.replace(base, arm_mount=self.arm_mount, spec=RobotSpec(
            None, self.spec.base, mount_frame=None))

    @functools.cached_property
    def reference_robot(self) -> Robot:
        """The robot whose flat-ground FAC normalises this one's: a locked arm held at home.

        A free arm or a base is its own reference (its state sets the arm at
        :attr:`arm_home`); a locked arm's reference is the same arm locked at home, so that
        every locked configuration is compared against one common value.
        """
        if self.unlocked_robot is None:
            return self
        if self.held_joints:  # the same selection, the held joints at home
            return self.unlocked_robot.with_free_joints(self.arm_joint_names,
                                                        self.unlocked_robot.arm_home)
        return self.unlocked_robot.locked(self.unlocked_robot.arm_home)

    def arm_joint_index(self, joint: str | int) -> int:
        """Index in :attr:`arm_joint_names` of a joint name, or of a 1-based joint number."""
        if isinstance(joint, bool):
            raise InputError(f"an arm joint is a name or a 1-based number, got {joint!r}")
        if isinstance(joint, int | np.integer) or (isinstance(joint, str) and joint.isdigit()):
            number = int(joint)
            if not 1 <= number <= self.n_arm:
                raise InputError(f"arm joint number {number} outside 1..{self.n_arm} of "
                                 f"{self.name!r} (joints {list(self.arm_joint_names)})")
            return number - 1
        if joint not in self.arm_joint_names:
            raise InputError(f"robot {self.name!r} has no arm joint {joint!r}; its joints: "
                             f"{list(self.arm_joint_names)} (or numbers 1..{self.n_arm})")
        return self.arm_joint_names.index(joint)

    def with_free_joints(self, joints: Sequence[str | int],
                         arm_angles: Sequence[float] | np.ndarray | None = None) -> Robot:
        """The same robot with only ``joints`` free; the other arm joints held (a partial lock).

        ``joints`` are names or 1-based numbers in :attr:`arm_joint_names` order (kept in that
        order); ``arm_angles`` (n_arm,) [rad] gives every arm joint's angle, of which the held
        joints' are used (default :attr:`arm_home`). Built with ``pinocchio.buildReducedModel``
        like :meth:`locked`: the held joints become fixed (their mass and pose stay, they move
        with the chassis), the free joints' accelerations are the controls 2.. Selecting every
        joint gives the robot back; selecting none is :meth:`locked`.

        Raises
        ------
        InputError
            No free arm, an unknown or repeated joint, or held angles outside the limits.
        """
        if not self.has_free_arm or self.held_joints:
            what = ("has joints held already: select from its unlocked_robot"
                    if self.held_joints else "has no free arm")
            raise InputError(f"robot {self.name!r} {what}")
        indices = [self.arm_joint_index(j) for j in joints]
        if len(set(indices)) != len(indices):
            raise InputError(f"free joints repeat a joint: {list(joints)}")
        angles = self.arm_home if arm_angles is None else np.asarray(arm_angles, dtype=float)
        q = self.configuration(angles)
        if not indices:
            return self.locked(q[self.arm_q_indices()])
        free = sorted(indices)
        if len(free) == self.n_arm:
            return self
        held = [i for i in range(self.n_arm) if i not in free]
        held_angles = q[self.arm_q_indices()][held]
        outside = [f"{self.arm_joint_names[i]} = {a:.6g} rad not in [{self.arm_lower[i]:.6g}, "
                   f"{self.arm_upper[i]:.6g}]" for i, a in zip(held, held_angles, strict=True)
                   if not self.arm_lower[i] - 1e-12 <= a <= self.arm_upper[i] + 1e-12]
        if outside:
            raise InputError("held angles outside the joint limits: " + "; ".join(outside))
        held_names = [self.arm_joint_names[i] for i in held]
        model, visual = pin.buildReducedModel(
            self.model, self.visual_model, [self.model.getJointId(n) for n in held_names], q)
        assert self.arm_model is not None
        arm_q = pin.neutral(self.arm_model)
        for name, angle in zip(held_names, held_angles, strict=True):
            arm_q[self.arm_model.joints[self.arm_model.getJointId(name)].idx_q] = angle
        arm_model = pin.buildReducedModel(
            self.arm_model, [self.arm_model.getJointId(n) for n in held_names], arm_q)
        degrees = ",".join(f"{n}={d:g}" for n, d in zip(
            held_names, np.round(np.degrees(held_angles), 6), strict=True))
        model.name = f"{self.name}[held {degrees} deg]"
        arm_model.name = self.arm_model.name
        pick = np.array(free)
        return dataclasses.replace(
            self, name=model.name, model=model, visual_model=visual,
            arm_joint_names=tuple(self.arm_joint_names[i] for i in free),
            arm_lower=_readonly(self.arm_lower[pick]), arm_upper=_readonly(self.arm_upper[pick]),
            arm_velocity_limit=_readonly(self.arm_velocity_limit[pick]),
            arm_home=_readonly(self.arm_home[pick]), arm_model=arm_model, unlocked_robot=self,
            held_joints=tuple((n, float(a)) for n, a in zip(held_names, held_angles,
                                                             strict=True)),
            spec=dataclasses.replace(
                self.spec, held=tuple(float(a) for a in q[self.arm_q_indices()]),
                free_joints=tuple(self.arm_joint_names[i] for i in free)))

    def locked(self, arm_angles: np.ndarray | tuple[float, ...]) -> Robot:
        """The same robot with its arm held rigidly at ``arm_angles`` [rad] (Fig. 14c).

        Built with ``pinocchio.buildReducedModel``: the arm joints become fixed, so the arm's
        mass and pose stay in the model but its accelerations are no longer controls
        (``n_arm == 0``, 2-D FAC ``(vdot, heading_accel)``). The arm still moves with the
        chassis.

        Raises
        ------
        InputError
            No free arm to lock, or ``arm_angles`` of the wrong length, not finite, or outside
            the joint position limits.
        """
        if not self.has_free_arm:
            what = "is locked already" if self.is_locked else "has no arm"
            raise InputError(f"robot {self.name!r} {what}; lock a robot with a free arm")
        if arm_angles is None:
            raise InputError(f"locked() needs {self.n_arm} arm angles [rad], got None")
        q = self.configuration(np.asarray(arm_angles, dtype=float).reshape(-1))
        angles = q[self.arm_q_indices()]
        outside = [f"{name} = {a:.6g} rad not in [{lo:.6g}, {hi:.6g}]" for name, a, lo, hi in zip(
            self.arm_joint_names, angles, self.arm_lower, self.arm_upper, strict=True)
            if not lo - 1e-12 <= a <= hi + 1e-12]
        if outside:
            raise InputError("arm angles outside the joint limits: " + "; ".join(outside))
        ids = [self.model.getJointId(n) for n in self.arm_joint_names]
        model, visual = pin.buildReducedModel(self.model, self.visual_model, ids, q)
        degrees = ",".join(f"{d:g}" for d in np.round(np.degrees(angles), 6))
        model.name = f"{self.name}[locked {degrees} deg]"
        empty = _readonly(np.zeros(0))
        spec = dataclasses.replace(self.spec, held=tuple(float(a) for a in angles))
        if self.held_joints and self.unlocked_robot is not None:  # every arm joint held now
            full = dict(self.held_joints) | dict(zip(self.arm_joint_names, angles, strict=True))
            spec = dataclasses.replace(self.spec, free_joints=(), held=tuple(
                float(full[n]) for n in self.unlocked_robot.arm_joint_names))
        full = (self.unlocked_robot if self.held_joints and self.unlocked_robot is not None
                else self)
        return dataclasses.replace(
            self, name=model.name, model=model, visual_model=visual, arm_joint_names=(),
            arm_lower=empty, arm_upper=empty, arm_velocity_limit=empty, arm_home=empty,
            held_arm_angles=_readonly(angles), unlocked_robot=full, held_joints=(), spec=spec)


@functools.lru_cache(maxsize=32)
def _scratch_data(model: pin.Model) -> pin.Data:
    """Pinocchio work space of ``model``, made once (``createData`` costs more than the CoM)."""
    return model.createData()


# ----------------------------------------------------------------------------------------------
# files


def urdf_path(name: str) -> pathlib.Path:
    """Path of a URDF shipped in the package ``mm_fac.urdf``.

    Parameters
    ----------
    name : str
        File stem or name, e.g. ``"paper_base"`` or ``"paper_base.urdf"``.

    Raises
    ------
    RobotModelError
        If no such file is installed (the message lists the available ones).
    """
    root = importlib.resources.files("mm_fac.urdf")
    file_name = name if name.endswith(".urdf") else f"{name}.urdf"
    path = pathlib.Path(str(root / file_name))
    if not path.is_file():
        available = sorted(p.name for p in pathlib.Path(str(root)).glob("*.urdf"))
        raise RobotModelError(
            f"no URDF named {file_name!r} in mm_fac.urdf ({root}); available: {available}"
        )
    return path


def _erd_robots_dir() -> pathlib.Path:
    """``.../share/example-robot-data/robots`` of the installed example-robot-data."""
    try:
        files = importlib.metadata.files("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotModelError(
            "example-robot-data is not installed (pip install example-robot-data)"
        ) from exc
    for f in files or ():
        parts = f.parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("robots")
            if i > 0 and parts[i - 1] == "example-robot-data" and parts[i - 2] == "share":
                located = pathlib.Path(str(f.locate()))
                return located.parents[len(parts) - i - 2]
    raise RobotModelError("cannot find share/example-robot-data/robots among the package files")


def _check_urdf_file(path: pathlib.Path, what: str) -> ET.Element:
    """Check that ``path`` is a readable, well-formed URDF; return its ``<robot>`` element."""
    if not path.is_file():
        raise RobotModelError(f"{what} URDF not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotModelError(f"{what} URDF {path} is malformed XML: {exc}") from exc
    if root.tag != "robot":
        raise RobotModelError(
            f"{what} URDF {path} is not a URDF: root element is <{root.tag}>, not <robot>"
        )
    return root


def _root_link(root: ET.Element, path: pathlib.Path) -> ET.Element:
    links = {link.get("name"): link for link in root.findall("link")}
    children = {c.get("link") for c in root.findall("joint/child")}
    roots = [link for name, link in links.items() if name not in children]
    if len(roots) != 1:
        raise RobotModelError(
            f"URDF {path} must have exactly one root link, found {[r.get('name') for r in roots]}"
        )
    return roots[0]


def _build_model(path: pathlib.Path, what: str, free_flyer: bool) -> pin.Model:
    try:
        if free_flyer:
            return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(
            f"{what} URDF {path} could not be parsed by Pinocchio: {exc}"
        ) from exc


def _build_visual(
    model: pin.Model, path: pathlib.Path, package_dirs: list[str]
) -> pin.GeometryModel:
    """Visual geometry of ``model``; an empty model (with a warning) if meshes don't load."""
    try:
        return pin.buildGeomFromUrdf(
            model, str(path), pin.GeometryType.VISUAL, package_dirs=package_dirs
        )
    except (RuntimeError, ValueError, OSError) as exc:
        warnings.warn(
            f"visual geometry of {path} not loaded ({exc}); using a model without visuals",
            stacklevel=3,
        )
        return pin.GeometryModel()


def _rename_duplicate_frames(model: pin.Model) -> None:
    """Make frame names unique (a URDF may name a fixed joint like its child link).

    ``pinocchio.appendModel`` looks frames up by name; a non-body frame sharing its name with
    another frame gets the suffix ``_<type>`` (e.g. ``gripperStator_FIXED_JOINT``).
    """
    names = [f.name for f in model.frames]
    for i, f in enumerate(model.frames):
        if names.count(f.name) > 1 and f.type != pin.FrameType.BODY:
            model.frames[i].name = f"{f.name}_{f.type.name}"


def _frame_translation(model: pin.Model, data: pin.Data, frame: str) -> np.ndarray:
    return np.array(data.oMf[model.getFrameId(frame)].translation)


# ----------------------------------------------------------------------------------------------
# loaders


def load_base(
    path: str | pathlib.Path | None = None, mount_frame: str | None = "arm_mount"
) -> Robot:
    """Load a wheeled base (no arm) from its URDF.

    The URDF's root link is the chassis. Its origin must be at its centre of mass (it becomes
    frame ``B``), it must carry an ``<inertial>``, and the base must have the frames
    :data:`WHEEL_CONTACT_FRAMES` and ``mount_frame``, and no movable joint.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        Base URDF; default the shipped ``paper_base.urdf``.
    mount_frame : str or None
        Frame where an arm is mounted; its position in ``B`` becomes :attr:`Robot.arm_mount`.
        ``None`` accepts a base without it (``arm_mount`` is then ``(0, 0, 0)``).

    Raises
    ------
    RobotModelError
        Missing file, malformed XML/URDF, chassis without ``<inertial>`` or with its centre of
        mass off the link origin, missing wheel contact or mount frame, movable joints.
    """
    p = urdf_path(_DEFAULT_BASE) if path is None else pathlib.Path(path)
    root = _check_urdf_file(p, "base")
    chassis = _root_link(root, p)
    if chassis.find("inertial") is None:
        raise RobotModelError(
            f"base URDF {p}: root link {chassis.get('name')!r} (the chassis) has no <inertial>; "
            "the chassis must carry the base's mass and inertia"
        )
    model = _build_model(p, "base", free_flyer=True)
    if model.njoints != 2:
        movable = [model.names[i] for i in range(2, model.njoints)]
        raise RobotModelError(
            f"base URDF {p} has movable joints {movable}; a base must be one rigid body "
            "(attach arms with load_robot)"
        )
    missing = [f for f in WHEEL_CONTACT_FRAMES if not model.existFrame(f)]
    if missing:
        raise RobotModelError(f"base URDF {p} lacks wheel contact frame(s): {missing}")
    if mount_frame is not None and not model.existFrame(mount_frame):
        raise RobotModelError(f"base URDF {p} lacks the arm mount frame {mount_frame!r}")

    inertia = model.inertias[1]
    if np.linalg.norm(inertia.lever) > _COM_TOL:
        raise RobotModelError(
            f"base URDF {p}: the base centre of mass is at {np.array(inertia.lever)} m from the "
            f"origin of link {chassis.get('name')!r}; frame B must be at the chassis centre of "
            "mass (put the link origin there)"
        )
    if inertia.mass <= 0.0:
        raise RobotModelError(f"base URDF {p}: chassis mass must be > 0, got {inertia.mass} kg")

    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    offsets = np.array([_frame_translation(model, data, f) for f in WHEEL_CONTACT_FRAMES])
    mount = np.zeros(3) if mount_frame is None else _frame_translation(model, data, mount_frame)
    visual = _build_visual(model, p, [str(p.parent)])
    empty = np.zeros(0)
    return Robot(
        spec=RobotSpec(None, _absolute(path), mount_frame=mount_frame),
        name=model.name,
        model=model,
        visual_model=visual,
        base_mass=float(inertia.mass),
        base_inertia=_readonly(inertia.inertia),
        wheels=Wheels.points(offsets, WHEEL_NAMES),
        drive=Drive("skid", track=float(np.ptp(offsets[:, 1]))),
        arm_mount=_readonly(mount),
        arm_joint_names=(),
        arm_lower=_readonly(empty),
        arm_upper=_readonly(empty),
        arm_velocity_limit=_readonly(empty),
        arm_home=_readonly(empty),
        urdf_paths=(str(p),),
    )


def _resolve_arm(arm: str) -> tuple[pathlib.Path, tuple[str, ...], list[str]]:
    """Arm URDF path, joints to lock, and package dirs for its meshes."""
    if arm == "paper":
        p = urdf_path(_PAPER_ARM)
        return p, (), [str(p.parent)]
    if arm in _ERD_ARMS:
        robots = _erd_robots_dir()
        rel, locked = _ERD_ARMS[arm]
        # package://example-robot-data/robots/... resolves against .../share
        return robots / rel, locked, [str(robots.parent.parent)]
    looks_like_path = arm.endswith(".urdf") or "/" in arm or "\\" in arm
    if looks_like_path:
        p = pathlib.Path(arm)
        return p, (), [str(p.parent)]
    raise RobotModelError(
        f"unknown arm {arm!r}; valid names: {list(ARM_NAMES)}, None/'none' for no arm, "
        "or a path to an arm URDF"
    )


def arm_joint_count(arm: str | None) -> int | None:
    """Movable joints :func:`load_robot` would give ``arm``, from its kinematics alone.

    Loading a robot builds its visual geometry too (about 1 s for the example-robot-data arms);
    this reads only the URDF's joints, so a caller can size a grid before loading. ``None``
    if the arm cannot be resolved or has a joint :func:`load_robot` refuses (it says why).
    """
    if arm is None or arm == "none":
        return 0
    try:
        path, locked, _ = _resolve_arm(arm)
        model = pin.buildModelFromUrdf(str(path))
    except (RobotModelError, RuntimeError, ValueError, OSError):
        return None
    joints = [model.joints[i] for i in range(1, model.njoints)]
    if any(j.nq != 1 or j.nv != 1 for j in joints):
        return None
    return len(joints) - sum(1 for name in locked if model.existJointName(name))


UNLIMITED_JOINT_RANGE: Final = (-np.pi, np.pi)
"""Position range [rad] of an arm joint whose URDF gives none (``lower = upper``)."""


def _position_limits(names: tuple[str, ...], lower: np.ndarray, upper: np.ndarray,
                     path: pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    """The URDF's joint ranges, [rad] or [m].

    A joint without one (urdfdom reads ``lower = upper = 0``) gets
    :data:`UNLIMITED_JOINT_RANGE`, with a warning.
    """
    lower, upper = np.array(lower, dtype=float), np.array(upper, dtype=float)
    missing = ~(upper > lower)
    if np.any(missing):
        lower[missing], upper[missing] = UNLIMITED_JOINT_RANGE
        joints = [n for n, m in zip(names, missing, strict=True) if m]
        warnings.warn(f"arm URDF {path}: joints {joints} have no position range (lower = "
                      "upper); using [-pi, pi] rad", stacklevel=3)
    return lower, upper


def load_robot(
    arm: str | None = "paper",
    base_path: str | pathlib.Path | None = None,
    mount_frame: str = "arm_mount",
) -> Robot:
    """Load a base and mount an arm on it (``pinocchio.appendModel``).

    The arm's root (its URDF root link, or its ``universe`` frame) is attached with the
    identity pose at the base frame ``mount_frame``.

    Parameters
    ----------
    arm : str or None
        ``"paper"`` (the shipped ``paper_arm.urdf``); ``None`` or ``"none"`` for the base only;
        an example-robot-data arm (``"z1"``, ``"ur5"``, ``"asr_twodof"``, ``"panda"``; gripper
        and finger joints are locked at 0); or a path to an arm URDF (fixed base, 1-DoF joints).
    base_path : str or pathlib.Path, optional
        Base URDF (default ``paper_base.urdf``), see :func:`load_base`.
    mount_frame : str
        Base frame the arm is mounted at.

    Raises
    ------
    RobotModelError
        Bad base (see :func:`load_base`), unknown arm name, missing or malformed arm URDF, arm
        joints with more than one degree of freedom, name clashes between base and arm.
    """
    base = load_base(base_path, mount_frame=mount_frame)
    if arm is None or arm == "none":
        return base
    arm_file, locked, package_dirs = _resolve_arm(arm)
    _check_urdf_file(arm_file, "arm")
    arm_model = _build_model(arm_file, "arm", free_flyer=False)
    arm_visual = _build_visual(arm_model, arm_file, package_dirs)
    if locked:
        ids = [arm_model.getJointId(n) for n in locked if arm_model.existJointName(n)]
        arm_model, arm_visual = pin.buildReducedModel(
            arm_model, arm_visual, ids, pin.neutral(arm_model)
        )
    if arm_model.njoints < 2:
        raise RobotModelError(f"arm URDF {arm_file} has no movable joint")
    bad = [
        arm_model.names[i]
        for i in range(1, arm_model.njoints)
        if arm_model.joints[i].nq != 1 or arm_model.joints[i].nv != 1
    ]
    if bad:
        raise RobotModelError(
            f"arm URDF {arm_file}: joints {bad} are not 1-DoF (revolute/prismatic); "
            "continuous and multi-DoF arm joints are not supported"
        )
    _rename_duplicate_frames(arm_model)
    clash = {f.name for f in base.model.frames} & {f.name for f in arm_model.frames}
    clash.discard("universe")
    if clash:
        raise RobotModelError(
            f"arm URDF {arm_file} and base URDF {base.urdf_paths[0]} share names {sorted(clash)}"
        )

    mount_id = base.model.getFrameId(mount_frame)
    model, visual = pin.appendModel(
        base.model, arm_model, base.visual_model, arm_visual, mount_id, pin.SE3.Identity()
    )
    model.name = f"{base.model.name}+{arm_model.name}"
    names = tuple(arm_model.names[i] for i in range(1, arm_model.njoints))
    idx_q = [model.joints[model.getJointId(n)].idx_q for n in names]
    idx_v = [model.joints[model.getJointId(n)].idx_v for n in names]
    lower, upper = _position_limits(names, model.lowerPositionLimit[idx_q],
                                    model.upperPositionLimit[idx_q], arm_file)
    velocity = np.array(model.velocityLimit[idx_v], dtype=float)
    still = [n for n, v in zip(names, velocity, strict=True) if not v > 0]
    if still:
        warnings.warn(f"arm URDF {arm_file}: joints {still} have velocity limit 0: the planners "
                      "keep them still (set <limit velocity=...> to move them)", stacklevel=2)
    return Robot(
        name=model.name,
        model=model,
        visual_model=visual,
        base_mass=base.base_mass,
        base_inertia=base.base_inertia,
        wheels=base.wheels,
        drive=base.drive,
        arm_mount=base.arm_mount,
        arm_joint_names=names,
        arm_lower=_readonly(lower),
        arm_upper=_readonly(upper),
        arm_velocity_limit=_readonly(velocity),
        arm_home=_readonly(np.clip(np.zeros(len(names)), lower, upper)),
        urdf_paths=(base.urdf_paths[0], str(arm_file)),
        arm_model=arm_model,
        spec=RobotSpec(arm if arm in ARM_NAMES else _absolute(arm), _absolute(base_path),
                       mount_frame=mount_frame),
    )
