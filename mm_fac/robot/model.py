"""The robot: a Pinocchio model of chassis and arm, its wheels and drive, locked arms.

:func:`load_robot` builds a :class:`Robot` from a shipped robot NAME, a robot description
(TOML, :mod:`mm_fac.robot.description`) or a URDF file (a whole mobile manipulator, or a base
alone). The URDFs and descriptions in the package ``mm_fac.urdf`` are the single source of
truth for every number of the shipped robots (the "paper" robot of Singh & Krishna 2015,
section 6, see mm_fac.conventions; a Husky with a UR5; a TIAGo): this module reads them.

Frames
------
``B`` is the base frame: origin at the chassis centre of mass, the axes of the robot URDF's
root link (x forward, y left, z up). Every model built here has a free-flyer root joint placed
at ``B`` (``q[:7]`` = position and quaternion ``(x, y, z, qx, qy, qz, qw)`` of ``B`` in the
world), followed by the arm joints. With the free flyer at identity (see
:meth:`Robot.configuration`) world coordinates are ``B`` coordinates.

How a robot is built
--------------------
1. The robot URDF with a free flyer at its root link; wheels, arm chain and held joints found
   (:mod:`mm_fac.robot.parts`).
2. The wheel joints and held joints locked at their values (``pinocchio.buildReducedModel``):
   the free-flyer body is the chassis, its mass, centre of mass and inertia composed by
   Pinocchio; then re-rooted at that centre of mass (:mod:`mm_fac.robot.composition`).
3. An arm URDF appended at its mount (``pinocchio.appendModel``), or a one-file robot's arm
   chain kept; ``arm_model`` is the arm alone.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import pathlib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import pinocchio as pin

from mm_fac.errors import InputError, MmFacError, RobotModelError
from mm_fac.robot.composition import lock_joints, reroot_at_com, submodel
from mm_fac.robot.description import (
    DriveDescription,
    RobotDescription,
    WheelsDescription,
    find_description,
    robot_names,
)
from mm_fac.robot.drive import Drive
from mm_fac.robot.parts import WheelPart, find_arm_chain, find_wheels, held_joints
from mm_fac.robot.urdf import (
    UrdfTree,
    build_model,
    build_visual,
    read_urdf,
    rename_duplicate_frames,
)
from mm_fac.robot.wheels import LATERAL_RATIO, Wheels, counter_clockwise, default_stiffness

__all__ = [
    "UNLIMITED_JOINT_RANGE",
    "Robot",
    "RobotSpec",
    "arm_joint_count",
    "load_robot",
    "robot_names",
]

def _readonly(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class RobotSpec:
    """How to rebuild a robot: what :func:`load_robot` loaded, and the held arm angles.

    Attributes
    ----------
    robot : str
        A shipped robot name or an absolute path (URDF or description).
    with_arm : bool
        Whether the arm is kept (``False``: :meth:`Robot.without_arm`, or a robot without one).
    held : tuple of float or None
        Arm joint angles [rad] the arm is locked at (:meth:`Robot.locked`), ``None`` if free.
        With ``free_joints``, the angles of every arm joint, the held ones at theirs.
    free_joints : tuple of str or None
        The arm joints whose accelerations are controls (:meth:`Robot.with_free_joints`);
        ``None``: all of them (or none, when ``held`` locks the arm).
    """

    robot: str = "paper"
    with_arm: bool = True
    held: tuple[float, ...] | None = None
    free_joints: tuple[str, ...] | None = None

    @property
    def arm_mode(self) -> str:
        """``"none"`` (no arm), ``"free"`` (arm accelerations are controls) or ``"locked"``."""
        if not self.with_arm:
            return "none"
        return "free" if self.held is None or self.free_joints else "locked"

    def load(self) -> Robot:
        """Build the robot this spec describes."""
        robot = load_robot(self.robot, with_arm=self.with_arm)
        if self.free_joints is not None:
            return robot.with_free_joints(self.free_joints, self.held)
        return robot if self.held is None else robot.locked(self.held)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {"robot": self.robot, "with_arm": self.with_arm,
                "held": None if self.held is None else list(self.held),
                "free_joints": None if self.free_joints is None else list(self.free_joints)}

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> RobotSpec:
        """Inverse of :meth:`as_dict`: exactly the keys it writes (else :class:`InputError`)."""
        keys = {"robot", "with_arm", "held", "free_joints"}
        if not isinstance(data, dict) or set(data) != keys:
            got = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise InputError(f"a robot spec needs exactly the keys {sorted(keys)}, got {got}")
        if not isinstance(data["with_arm"], bool):
            raise InputError(f"robot spec with_arm must be true or false, got "
                             f"{data['with_arm']!r}")
        held, free = data["held"], data["free_joints"]
        return cls(str(data["robot"]), data["with_arm"],
                   None if held is None else tuple(float(a) for a in held),  # type: ignore[union-attr]
                   None if free is None else tuple(str(n) for n in free))  # type: ignore[union-attr]


@dataclass(frozen=True, eq=False)
class Robot:
    """A wheeled base, optionally with an arm, as a Pinocchio model plus wheel geometry.

    Attributes
    ----------
    name : str
        The robot's name (its description's), with what was held or locked.
    model : pinocchio.Model
        Free-flyer root joint at the chassis centre of mass (frame ``B``), then the arm joints:
        ``nq = 7 + n_arm``, ``nv = 6 + n_arm``.
    visual_model : pinocchio.GeometryModel
        Visual geometry; empty for parts whose meshes could not be resolved.
    base_mass : float
        Mass of the chassis [kg]: every link rigidly attached to the root, the wheels and the
        held joints' links (composed by Pinocchio), the arm excluded.
    base_inertia : numpy.ndarray
        (3, 3) rotational inertia of the chassis about its centre of mass (B's origin), in
        ``B`` [kg m^2].
    wheels : Wheels
        The ground contacts (:class:`~mm_fac.robot.wheels.Wheels`): names, hubs in ``B``
        from the chassis centre of mass [m], radii, axes, shapes, what each carries, the
        contact stiffness [N/m] (the description's ``[wheels]`` stiffness keys, defaults from
        the total mass of the robot as built); in the robot's wheel order
        (counter-clockwise seen from above).
    drive : Drive
        Drive type and speed limits (:class:`~mm_fac.robot.drive.Drive`).
    arm_mount : numpy.ndarray
        (3,) position of the arm's root in ``B`` [m] (zeros for a robot without arm mount).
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
        The URDF files the model was built from: the robot's first, then an appended arm's.
    arm_model : pinocchio.Model or None
        The arm alone, fixed base at its root (held joints such as grippers locked), carried
        at :attr:`arm_mount` / :attr:`arm_mount_rotation`; ``None`` without an arm. Used for
        the arm's reaction wrench (eq. 37-38).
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
    arm_mount_rotation : numpy.ndarray
        (3, 3) orientation of the arm's root in ``B``.
    arm_name : str or None
        The arm: a name of :data:`~mm_fac.robot.description.ARM_URDFS`, an arm URDF path, or
        ``"chain"`` for an arm inside the robot's URDF; ``None`` without an arm.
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
    arm_mount_rotation: np.ndarray = dataclasses.field(default_factory=lambda: _readonly(
        np.eye(3)))
    arm_name: str | None = None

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
        """The same base without the arm (reloaded from :attr:`spec` without it).

        Visuals are loaded if this robot has any.
        """
        if self.arm_model is None:
            return self
        return load_robot(self.spec.robot, with_arm=False,
                          visuals=self.visual_model.ngeoms > 0)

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
# loading

UNLIMITED_JOINT_RANGE: Final = (-np.pi, np.pi)
"""Position range [rad] of an arm joint whose URDF gives none (``lower = upper``)."""

_FREE_FLYER: Final = 1  # joint id of the root joint


def _position_limits(names: tuple[str, ...], lower: np.ndarray, upper: np.ndarray,
                     path: str) -> tuple[np.ndarray, np.ndarray]:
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
                      "upper); using [-pi, pi] rad", stacklevel=4)
    return lower, upper


def _hold_configuration(model: pin.Model, held: dict[str, float]) -> np.ndarray:
    """Neutral configuration with the held joints at their values, clipped into their limits."""
    q = pin.neutral(model)
    for name, value in held.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            q[joint.idx_q] = np.clip(value, lo, hi) if hi > lo else value
        elif joint.nq == 2 and joint.nv == 1:  # continuous: (cos, sin)
            q[joint.idx_q:joint.idx_q + 2] = (np.cos(value), np.sin(value))
        else:
            raise RobotModelError(f"joint {name!r} ({joint.shortname()}) cannot be held")
    return q


def _canonical_axis(axis: np.ndarray) -> np.ndarray:
    """``axis`` or ``-axis``: the one pointing left (B's +y), else forward, else up."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    for k in (1, 0, 2):
        if abs(axis[k]) > 1e-12:
            return axis if axis[k] > 0 else -axis
    return axis


def _contact_name(link: str) -> str:
    name = link[:-len("_contact")] if link.endswith("_contact") else link
    return name[len("wheel_"):] if name.startswith("wheel_") and len(name) > 6 else name


def _place_wheels(model: pin.Model, parts: list[WheelPart], path: pathlib.Path,
                  omni: tuple[str, ...] = ()) -> Wheels:
    """The wheels in B (``model`` re-rooted), counter-clockwise from above."""
    hubs, axes = [], []
    for part in parts:
        if not model.existFrame(part.link):
            raise RobotModelError(f"URDF {path}: no frame {part.link!r} for {part.kind} "
                                  f"{part.name!r}")
        frame = model.frames[model.getFrameId(part.link)]
        if frame.parentJoint != _FREE_FLYER:
            raise RobotModelError(f"URDF {path}: {part.kind} {part.name!r} moves with joint "
                                  f"{model.names[frame.parentJoint]!r}, not with the chassis")
        rotation, hub = np.array(frame.placement.rotation), np.array(frame.placement.translation)
        axis = np.array([0.0, 1.0, 0.0]) if part.axis is None else rotation @ part.axis
        if part.shape == "point":
            hub = hub - part.radius * np.array([0.0, 0.0, 1.0])
        hubs.append(hub)
        axes.append(_canonical_axis(axis))
    order = counter_clockwise(np.array(hubs)[:, :2])
    return Wheels(
        names=tuple(_contact_name(parts[i].name) if parts[i].kind == "point" else parts[i].name
                    for i in order),
        hubs=np.array(hubs)[order],
        radii=np.array([0.0 if parts[i].shape == "point" else parts[i].radius for i in order]),
        axes=np.array(axes)[order], shapes=tuple(parts[i].shape for i in order),
        kinds=tuple("caster" if parts[i].kind == "caster" else
                    "omni" if parts[i].name in omni else "wheel" for i in order),
        joints=tuple(None if parts[i].kind == "point" else parts[i].name for i in order))


def _stiffness(table: WheelsDescription, wheels: Wheels, mass: float, where: str
               ) -> np.ndarray:
    """(n, 3) contact stiffness [N/m], ``(T, N, L)``: the ``[wheels]`` keys, else the defaults.

    The defaults (:func:`mm_fac.robot.wheels.default_stiffness`) from ``mass`` [kg], the robot's
    total mass as built; a missing ``lateral_stiffness`` is ``LATERAL_RATIO`` times the normal
    one, a missing ``traction_stiffness`` the normal one (the drive shares traction equally).
    """
    n = wheels.n

    def given(key: str, default: np.ndarray) -> np.ndarray:
        value = getattr(table, key)
        if value is None:
            return default
        if isinstance(value, tuple) and len(value) != n:
            raise RobotModelError(f"robot description {where}: [wheels] {key} has {len(value)} "
                                  f"values for the {n} wheels {list(wheels.names)} (one number "
                                  "for all, or one per wheel in this order)")
        return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()

    normal = given("normal_stiffness", default_stiffness(wheels.kinds, mass,
                                                         table.static_sag)[:, 1])
    return np.column_stack([given("traction_stiffness", normal), normal,
                            given("lateral_stiffness", LATERAL_RATIO * normal)])


def _drive(drive: DriveDescription, parts: list[WheelPart], wheels: Wheels,
           where: str) -> Drive:
    """The drive of the description, its defaults from the wheels."""
    told = f"robot description {where} [drive]" + (f" ({drive.source})" if drive.source else "")
    sources: dict[str, str] = {}
    driven = [i for i, k in enumerate(wheels.kinds) if k == "wheel"]
    kind = drive.type or ("differential" if "caster" in wheels.kinds else "skid")
    sources["type"] = told if drive.type else (
        "default: differential (the base has casters)" if kind == "differential"
        else "default: skid (no casters)")
    track = drive.track
    if track is not None:
        sources["track"] = told
    elif len(driven) >= 2 and np.ptp(wheels.hubs[driven, 1]) > 0:
        track = float(np.ptp(wheels.hubs[driven, 1]))
        sources["track"] = "lateral distance between the driven wheels' hubs"
    wheel_speed = drive.max_wheel_speed
    if wheel_speed is not None:
        sources["max_wheel_speed"] = told
    else:
        by_joint = [p for p in parts if p.kind == "wheel" and p.joint is not None]
        if by_joint and len(by_joint) == len(driven) and all(
                p.velocity is not None and p.velocity > 0 and p.radius > 0 for p in by_joint):
            part = min(by_joint, key=lambda p: (p.velocity or 0.0) * p.radius)
            wheel_speed = (part.velocity or 0.0) * part.radius
            sources["max_wheel_speed"] = (f"URDF wheel joint {part.joint} velocity limit "
                                          f"{part.velocity:g} rad/s x radius {part.radius:g} m")
    for name in ("max_speed", "max_heading_rate", "max_reverse_speed"):
        if getattr(drive, name) is not None:
            sources[name] = told
    if not drive.reverse:
        sources["reverse"] = told
    try:
        return Drive(kind, track=track, max_wheel_speed=wheel_speed, max_speed=drive.max_speed,
                     max_heading_rate=drive.max_heading_rate,
                     max_reverse_speed=drive.max_reverse_speed, reverse=drive.reverse,
                     sources=sources)
    except InputError as error:
        raise RobotModelError(f"robot description {where}: {error}") from None


def _arm_urdf_model(description: RobotDescription, visuals: bool
                    ) -> tuple[pin.Model, pin.GeometryModel, pathlib.Path]:
    """An appended arm: its fixed-base model (locked joints locked, names prefixed)."""
    assert description.arm is not None
    arm = description.arm
    path, package_dirs = description.arm_file()
    read_urdf(path, "arm")
    model = build_model(path, "arm", free_flyer=False)
    visual = build_visual(model, path, package_dirs) if visuals else pin.GeometryModel()
    missing = [n for n in arm.lock if not model.existJointName(n)]
    if missing and arm.name is None:
        raise RobotModelError(f"arm URDF {path} has no joints {missing} to lock")
    model, visual = lock_joints(model, visual, [n for n in arm.lock if n not in missing],
                                pin.neutral(model))
    if model.njoints < 2:
        raise RobotModelError(f"arm URDF {path} has no movable joint")
    bad = [model.names[i] for i in range(1, model.njoints)
           if model.joints[i].nq != 1 or model.joints[i].nv != 1]
    if bad:
        raise RobotModelError(f"arm URDF {path}: joints {bad} are not 1-DoF (revolute/prismatic);"
                              " continuous and multi-DoF arm joints are not supported")
    rename_duplicate_frames(model)
    if arm.prefix:
        for i in range(1, model.njoints):
            model.names[i] = arm.prefix + model.names[i]
        for i in range(1, len(model.frames)):
            model.frames[i].name = arm.prefix + model.frames[i].name
        for geometry in visual.geometryObjects:
            geometry.name = arm.prefix + geometry.name
    return model, visual, path


def _build(description: RobotDescription, spec_name: str, with_arm: bool, visuals: bool
           ) -> Robot:
    """The robot of a description (steps in the module docstring)."""
    path, package_dirs = description.urdf_file()
    where = str(description.path or path)
    tree: UrdfTree = read_urdf(path)
    arm = description.arm
    appended = arm is not None and arm.appended
    named_chain = arm.joints if arm is not None and not appended else None
    parts = find_wheels(tree, description, exclude=set(named_chain or ()))
    wheel_joints = {p.joint for p in parts if p.joint is not None}
    chain = () if appended else find_arm_chain(tree, named_chain, wheel_joints)
    held = held_joints(tree, description, wheel_joints, chain)

    full = build_model(path, "robot", free_flyer=True)
    visual = build_visual(full, path, package_dirs) if visuals else pin.GeometryModel()
    q = _hold_configuration(full, held)
    model, visual = lock_joints(full, visual, sorted(wheel_joints) + sorted(held), q)
    if model.inertias[_FREE_FLYER].mass <= 0.0:
        raise RobotModelError(f"URDF {path}: the chassis (the links fixed to {tree.root!r}, the "
                              "wheels and held joints) has no mass; give its links <inertial>")
    model, visual, _ = reroot_at_com(model, visual)
    base_inertia = model.inertias[_FREE_FLYER]
    unknown = sorted(set(description.wheels.omni) - {p.name for p in parts if p.kind == "wheel"})
    if unknown:
        raise RobotModelError(f"robot description {description.path or description.name}: "
                              f"[wheels] omni {unknown} are not among the wheels "
                              f"{[p.name for p in parts if p.kind == 'wheel']}")
    wheels = _place_wheels(model, parts, path, description.wheels.omni)
    drive = _drive(description.drive, parts, wheels, where)

    mount = pin.SE3.Identity()
    if appended:
        assert arm is not None and arm.mount is not None
        if model.existFrame(arm.mount):
            frame = model.frames[model.getFrameId(arm.mount)]
            mount = frame.placement * pin.SE3(pin.rpy.rpyToMatrix(*arm.rpy), np.array(arm.xyz))
        elif with_arm:
            raise RobotModelError(f"URDF {path} lacks the arm mount frame {arm.mount!r}")
    elif chain:
        parent = tree.joints[chain[0]].parent
        mount = model.frames[model.getFrameId(parent)].placement

    arm_model, urdf_paths, arm_name = None, (str(path),), None
    if appended and with_arm:
        assert arm is not None and arm.mount is not None
        arm_model, arm_visual, arm_path = _arm_urdf_model(description, visuals)
        clash = {f.name for f in model.frames} & {f.name for f in arm_model.frames}
        clash.discard("universe")
        if clash:
            raise RobotModelError(f"arm URDF {arm_path} and robot URDF {path} share names "
                                  f"{sorted(clash)}; give the arm a prefix ([arm] prefix)")
        model, visual = pin.appendModel(
            model, arm_model, visual, arm_visual, model.getFrameId(arm.mount),
            pin.SE3(pin.rpy.rpyToMatrix(*arm.rpy), np.array(arm.xyz)))
        urdf_paths, arm_name = (str(path), str(arm_path)), arm.name or str(arm_path)
    elif chain and with_arm:
        ids = [model.getJointId(n) for n in chain]
        for before, after in zip([_FREE_FLYER, *ids], ids, strict=False):
            if model.parents[after] != before:
                raise RobotModelError(f"URDF {path}: arm joints {list(chain)} are not one chain")
        arm_model, _ = submodel(model, range(2, model.njoints), anchor=_FREE_FLYER, root=mount,
                                name=f"{description.name}_arm")
        arm_name = "chain"
    elif model.njoints > 2:  # a one-file robot without its arm: the chassis alone
        model, visual = submodel(model, [_FREE_FLYER], visual=visual)
    dropped = not with_arm and (appended or bool(chain))
    model.name = f"{description.name}[no arm]" if dropped else description.name

    names = tuple(model.names[i] for i in range(2, model.njoints))
    idx_q = [model.joints[model.getJointId(n)].idx_q for n in names]
    idx_v = [model.joints[model.getJointId(n)].idx_v for n in names]
    lower, upper = _position_limits(names, model.lowerPositionLimit[idx_q],
                                    model.upperPositionLimit[idx_q], urdf_paths[-1])
    velocity = np.array(model.velocityLimit[idx_v], dtype=float)
    still = [n for n, v in zip(names, velocity, strict=True) if not v > 0]
    if still:
        warnings.warn(f"arm URDF {urdf_paths[-1]}: joints {still} have velocity limit 0: the "
                      "planners keep them still (set <limit velocity=...> to move them)",
                      stacklevel=3)
    wheels = wheels.with_stiffness(_stiffness(description.wheels, wheels,
                                              float(pin.computeTotalMass(model)), where))
    return Robot(
        name=model.name, model=model, visual_model=visual,
        base_mass=float(base_inertia.mass), base_inertia=_readonly(base_inertia.inertia),
        wheels=wheels, drive=drive, arm_mount=_readonly(mount.translation),
        arm_mount_rotation=_readonly(mount.rotation), arm_joint_names=names,
        arm_lower=_readonly(lower), arm_upper=_readonly(upper),
        arm_velocity_limit=_readonly(velocity),
        arm_home=_readonly(_arm_home(description, names, lower, upper)),
        urdf_paths=urdf_paths, arm_model=arm_model, arm_name=arm_name,
        spec=RobotSpec(spec_name, with_arm=arm_model is not None))


def _arm_home(description: RobotDescription, names: tuple[str, ...], lower: np.ndarray,
              upper: np.ndarray) -> np.ndarray:
    """The description's ``[arm] home_deg`` [rad], or zeros clipped into the joint limits."""
    home = None if description.arm is None else description.arm.home
    where = description.path or description.name
    if home is None or not names:
        return np.clip(np.zeros(len(names)), lower, upper)
    if len(home) != len(names):
        raise RobotModelError(f"robot description {where}: [arm] home_deg has "
                              f"{len(home)} angles for the {len(names)} arm joints "
                              f"{list(names)}")
    home_arr = np.array(home)
    outside = [f"{n} = {np.degrees(a):.6g} deg" for n, a, lo, hi in zip(
        names, home_arr, lower, upper, strict=True) if not lo - 1e-12 <= a <= hi + 1e-12]
    if outside:
        raise RobotModelError(f"robot description {where}: [arm] home_deg "
                              f"outside the joint limits: {'; '.join(outside)}")
    return home_arr


def load_robot(robot: str | os.PathLike[str] = "paper", *, with_arm: bool = True,
               visuals: bool = True) -> Robot:
    """Load a robot: a shipped NAME, a robot description (``.toml``) or a URDF file.

    Parameters
    ----------
    robot : str or os.PathLike
        A shipped robot (:func:`robot_names`: ``paper``, ``paper_z1``, ``paper_ur5``,
        ``paper_panda``, ``paper_asr_twodof``, ``husky_ur5``, ``tiago``), or a path: a robot
        description (format: the README of ``mm_fac.urdf``) or a URDF, a whole mobile
        manipulator or a base alone (its parts found by the rules of
        :mod:`mm_fac.robot.parts`).
    with_arm : bool
        ``False``: the base alone (:meth:`Robot.without_arm`).
    visuals : bool
        ``False`` skips the visual geometry (meshes), for a robot that is not shown.

    Raises
    ------
    RobotModelError
        An unknown name (the message lists the valid ones), a missing or malformed file, an
        unknown key in a description, no wheels found, a wheel without radius, an ambiguous
        or non-1-DoF arm chain, fewer than 3 contacts, a chassis without mass, a missing mount
        frame, name clashes between robot and arm.
    """
    description, spec_name = find_description(robot)
    return _build(description, spec_name, with_arm, visuals)


def arm_joint_count(robot: str | os.PathLike[str]) -> int | None:
    """Free arm joints of :func:`load_robot` ``(robot)``, without loading its meshes.

    ``None`` if the robot cannot be loaded (:func:`load_robot` says why).
    """
    try:
        return load_robot(robot, visuals=False).n_arm
    except MmFacError:
        return None
