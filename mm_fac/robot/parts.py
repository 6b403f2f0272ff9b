"""Finding a robot's parts in its URDF: the wheels and casters, the arm chain, the held joints.

Rules (a description's ``[wheels]`` and ``[arm]`` tables override them):

- **wheels**: every ``continuous`` joint is a wheel, and every ``revolute`` joint whose child
  link carries a cylinder collision about the joint axis and nothing movable below it. Its
  child link's cylinder (shape ``disk``, axis the cylinder's) or sphere (``sphere``) collision
  gives the radius (the largest when there are several); a wheel without one needs a radius
  in the description. The hub is the child link's origin; the shape's centre must be on the
  wheel axis through it (cylinder) or at it (sphere).
- **point contacts**: without wheels found, the links named ``*_contact`` are the paper's
  point contacts (radius 0).
- **arm**: the longest chain of movable non-wheel joints from the root (two chains of that
  length are ambiguous: name one in ``[arm] joints``). Its joints must be revolute or
  prismatic (one degree of freedom).
- **held**: every other movable joint is held at 0 (or at the description's ``hold_*``),
  clipped into its limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.errors import RobotModelError
from mm_fac.robot.description import RobotDescription, WheelsDescription
from mm_fac.robot.urdf import Collision, UrdfTree

__all__ = ["ARM_JOINT_TYPES", "WheelPart", "find_arm_chain", "find_wheels", "held_joints"]

ARM_JOINT_TYPES = ("revolute", "prismatic")
"""URDF joint types an arm joint may have (one degree of freedom, bounded)."""

_ON_AXIS = 1e-6  # m, how far a wheel's collision centre may be off its axis
_PARALLEL = 1e-3  # |sin| of the angle between a cylinder's axis and its joint's axis


@dataclass(frozen=True)
class WheelPart:
    """A wheel or caster as the URDF (and the description) give it, before it is placed in B.

    Attributes
    ----------
    name : str
        The joint's name (a wheel on a joint) or the link's.
    link : str
        The link whose origin is the hub.
    joint : str or None
        The wheel's movable joint (locked at 0 in the chassis), ``None`` on a fixed joint.
    kind : str
        ``"wheel"``, ``"caster"`` or ``"point"`` (a ``*_contact`` frame).
    shape : str
        ``"disk"``, ``"sphere"`` or ``"point"``.
    radius : float
        [m].
    axis : numpy.ndarray or None
        (3,) rolling axis in the link's frame; ``None``: B's y.
    velocity : float or None
        The joint's ``<limit velocity>`` [rad/s].
    """

    name: str
    link: str
    joint: str | None
    kind: str
    shape: str
    radius: float
    axis: np.ndarray | None
    velocity: float | None


def _coaxial(collision: Collision, axis: np.ndarray) -> bool:
    cylinder_axis = collision.origin.rotation[:, 2]
    return (collision.shape == "cylinder"
            and float(np.linalg.norm(np.cross(cylinder_axis, axis))) <= _PARALLEL)


def _part(tree: UrdfTree, wheels: WheelsDescription, name: str, kind: str) -> WheelPart:
    """The wheel or caster ``name`` (a joint, or a link on a fixed joint)."""
    joint = tree.joints.get(name)
    if joint is not None:
        link = joint.child
    elif name in tree.links:
        link = name
        joint = tree.joint_of(link)
    else:
        raise RobotModelError(f"URDF {tree.path} has no joint or link {name!r} (named as a "
                              f"{kind} in the description)")
    moving = joint if joint is not None and joint.movable else None
    joint_axis = moving.axis if moving is not None else None
    collisions = tree.collisions.get(link, [])
    given = wheels.radius_of(name, link, moving.name if moving is not None else None)
    what = f"{kind} {name!r}" + (f" (joint {moving.name!r})" if moving is not None else "")
    if collisions:
        collision = max(collisions, key=lambda c: c.radius)
        if not collision.radius > 0:
            raise RobotModelError(f"URDF {tree.path}: {what}: the {collision.shape} collision "
                                  f"of link {link!r} has no radius > 0")
        centre = np.array(collision.origin.translation)
        shape = "disk" if collision.shape == "cylinder" else "sphere"
        axis = collision.origin.rotation[:, 2] if collision.shape == "cylinder" else joint_axis
        if collision.shape == "cylinder":
            assert axis is not None
            off = centre - float(centre @ axis) * axis
            if joint_axis is not None and not _coaxial(collision, joint_axis):
                raise RobotModelError(f"URDF {tree.path}: {what}: the cylinder of link {link!r}"
                                      f" has axis {np.round(axis, 6).tolist()}, not the joint "
                                      f"axis {joint_axis.tolist()}")
        else:
            off = centre
        if float(np.linalg.norm(off)) > _ON_AXIS:
            raise RobotModelError(f"URDF {tree.path}: {what}: the {collision.shape} collision of "
                                  f"link {link!r} is centred {np.round(off, 6).tolist()} m off "
                                  "the wheel axis through the link origin (the hub)")
        radius = collision.radius if given is None else given
    elif given is not None:
        radius, shape, axis = given, "disk" if joint_axis is not None else "sphere", joint_axis
    else:
        raise RobotModelError(
            f"URDF {tree.path}: {what}: link {link!r} has no cylinder or sphere collision and "
            "the description gives no radius ([wheels] radius)")
    shape = wheels.shape or shape
    if shape == "point":
        axis = joint_axis
    return WheelPart(name, link, moving.name if moving is not None else None, kind, shape,
                     float(radius), None if axis is None else np.array(axis, dtype=float),
                     moving.velocity if moving is not None else None)


def _rigid(tree: UrdfTree, link: str) -> bool:
    """Whether ``link`` is fixed to the root (no movable joint on the way)."""
    joint = tree.joint_of(link)
    while joint is not None:
        if joint.movable:
            return False
        joint = tree.joint_of(joint.parent)
    return True


def find_wheels(tree: UrdfTree, description: RobotDescription, exclude: set[str]
                ) -> list[WheelPart]:
    """The wheels and casters of ``tree`` (rules in the module docstring).

    ``exclude``: joints that are not wheels (a named arm chain).

    Raises
    ------
    RobotModelError
        No wheels found, a wheel without radius, a named part that does not exist.
    """
    wheels = description.wheels
    named = set(wheels.links) | set(wheels.casters) | set(wheels.joints or ())
    if wheels.joints is not None:
        for name in wheels.joints:
            joint = tree.joints.get(name)
            if joint is None or not joint.movable:
                what = "no joint" if joint is None else f"a {joint.type} joint"
                raise RobotModelError(f"URDF {tree.path}: wheel joint {name!r} is {what}; "
                                      "wheels on fixed joints go in [wheels] links")
        found = list(wheels.joints)
    else:
        found = []
        for joint in tree.joints.values():
            if joint.name in exclude or joint.name in named:
                continue
            if joint.type == "continuous" or (
                    joint.type == "revolute"
                    and any(_coaxial(c, joint.axis) for c in tree.collisions.get(joint.child, []))
                    and not any(tree.joints[j].movable for j in tree.below(joint.name))):
                found.append(joint.name)
    parts = [_part(tree, wheels, name, "wheel") for name in (*found, *wheels.links)]
    parts += [_part(tree, wheels, name, "caster") for name in wheels.casters]
    if not parts:
        contacts = [link for link in tree.links if link.endswith("_contact") and _rigid(tree, link)]
        parts = [WheelPart(link, link, None, "point", "point", 0.0, None, None)
                 for link in contacts]
    if not parts:
        raise RobotModelError(
            f"no wheels found in URDF {tree.path}: no continuous wheel joint (or revolute one "
            "with a cylinder collision about its axis) and no *_contact frames; name them in "
            "the description's [wheels] joints / links / casters")
    return parts


def find_arm_chain(tree: UrdfTree, named: tuple[str, ...] | None, wheels: set[str]
                   ) -> tuple[str, ...]:
    """The arm joints of a one-file robot, root to tip (rules in the module docstring).

    Raises
    ------
    RobotModelError
        A named joint that does not exist, is fixed or is not 1-DoF; a named chain that is not
        a chain; two longest chains.
    """
    if named is None:
        chains = tree.movable_chains(skip=wheels)
        if not chains:
            return ()
        longest = max(len(c) for c in chains)
        best = [c for c in chains if len(c) == longest]
        if len(best) > 1:
            listed = "; ".join(", ".join(c) for c in best)
            raise RobotModelError(
                f"URDF {tree.path}: {len(best)} candidate arm chains of {longest} movable "
                f"joints: {listed}; name the arm's joints in the description ([arm] joints)")
        named = best[0]
    for name in named:
        joint = tree.joints.get(name)
        if joint is None:
            raise RobotModelError(f"URDF {tree.path} has no arm joint {name!r}")
        if name in wheels:
            raise RobotModelError(f"URDF {tree.path}: joint {name!r} is a wheel and an arm joint")
        if joint.type not in ARM_JOINT_TYPES:
            raise RobotModelError(
                f"URDF {tree.path}: arm joint {name!r} is {joint.type}, not 1-DoF (revolute or "
                "prismatic); continuous and multi-DoF arm joints are not supported")
    for before, after in zip(named, named[1:], strict=False):
        if after not in tree.below(before):
            raise RobotModelError(f"URDF {tree.path}: arm joints {list(named)} are not one "
                                  f"chain: {after!r} is not below {before!r}")
    return tuple(named)


def held_joints(tree: UrdfTree, description: RobotDescription, wheels: set[str],
                arm: tuple[str, ...]) -> dict[str, float]:
    """Every movable joint that is neither a wheel nor an arm joint, and its value.

    Values: the description's ``hold`` [rad or m], else 0.

    Raises
    ------
    RobotModelError
        A held value for a joint that does not exist or is not held.
    """
    held = {j.name: 0.0 for j in tree.joints.values()
            if j.movable and j.name not in wheels and j.name not in arm}
    for name, (value, key) in description.hold.items():
        if name not in held:
            why = ("a wheel" if name in wheels else "an arm joint" if name in arm
                   else "not a movable joint" if name in tree.joints else "not in the URDF")
            raise RobotModelError(f"robot description {description.path}: cannot hold joint "
                                  f"{name!r}: it is {why}")
        prismatic = tree.joints[name].type == "prismatic"
        if prismatic != (key == "hold_m"):
            raise RobotModelError(
                f"robot description {description.path}: joint {name!r} is "
                f"{tree.joints[name].type}: hold it in {'hold_m' if prismatic else 'hold_deg'}")
        held[name] = value
    return held
