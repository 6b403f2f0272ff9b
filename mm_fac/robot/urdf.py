"""URDF helpers: files, the XML tree (joints, links, collision shapes), Pinocchio models.

Pinocchio builds the kinematics and inertias; what it does not keep (a joint's URDF type and
axis, a link's collision cylinders and spheres) is read here from the XML, so that wheels and
arm chains can be found before a model is reduced.
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import pathlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Final

import numpy as np
import pinocchio as pin

from mm_fac.errors import RobotModelError

__all__ = [
    "ERD_PREFIX",
    "MOVABLE",
    "Collision",
    "UrdfJoint",
    "UrdfTree",
    "build_model",
    "build_visual",
    "erd_robots_dir",
    "read_urdf",
    "rename_duplicate_frames",
    "resolve_file",
    "shipped_dir",
]

ERD_PREFIX: Final = "erd:"
"""A path ``erd:<folder>/<file>`` is relative to example-robot-data's ``robots/`` folder."""

MOVABLE: Final[tuple[str, ...]] = ("revolute", "continuous", "prismatic", "floating", "planar")
"""URDF joint types that move (``fixed`` does not)."""


def shipped_dir() -> pathlib.Path:
    """The folder of the package ``mm_fac.urdf`` (shipped URDFs and robot descriptions).

    In a source checkout (``urdf/`` next to the imported ``mm_fac/``) that folder, so that the
    code and the files it reads come from one tree even when an editable install of another
    checkout maps ``mm_fac.urdf`` elsewhere; else the installed package's.
    """
    checkout = pathlib.Path(__file__).resolve().parents[2] / "urdf"
    if (checkout / "__init__.py").is_file() and (checkout / "paper_base.urdf").is_file():
        return checkout
    return pathlib.Path(str(importlib.resources.files("mm_fac.urdf")))


def erd_robots_dir() -> pathlib.Path:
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
            if i > 1 and parts[i - 1] == "example-robot-data" and parts[i - 2] == "share":
                located = pathlib.Path(str(f.locate()))
                return located.parents[len(parts) - i - 2]
    raise RobotModelError("cannot find share/example-robot-data/robots among the package files")


def resolve_file(name: str, relative_to: pathlib.Path | None) -> tuple[pathlib.Path, list[str]]:
    """A URDF reference of a description: the file, and the package dirs for its meshes.

    ``erd:<path>`` is relative to example-robot-data's ``robots/`` folder (whose meshes are
    ``package://example-robot-data/robots/...``); any other relative path to ``relative_to``.
    """
    if name.startswith(ERD_PREFIX):
        robots = erd_robots_dir()
        return robots / name[len(ERD_PREFIX):], [str(robots.parent.parent)]
    path = pathlib.Path(name).expanduser()
    if not path.is_absolute() and relative_to is not None:
        path = relative_to / path
    return path, [str(path.parent)]


def _floats(text: str | None, default: tuple[float, ...], what: str) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise RobotModelError(f"{what}: {text!r} is not a list of numbers") from None
    if values.shape != (len(default),):
        raise RobotModelError(f"{what}: {text!r} needs {len(default)} numbers")
    return values


def _origin(element: ET.Element | None, what: str) -> pin.SE3:
    """``<origin xyz rpy>`` as an SE3 (URDF: ``Trans(xyz) Rot(rpy)``, rpy = Rz Ry Rx)."""
    if element is None:
        return pin.SE3.Identity()
    xyz = _floats(element.get("xyz"), (0.0, 0.0, 0.0), f"{what} origin xyz")
    rpy = _floats(element.get("rpy"), (0.0, 0.0, 0.0), f"{what} origin rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


@dataclass(frozen=True)
class Collision:
    """A cylinder or sphere collision shape of a link.

    Attributes
    ----------
    shape : str
        ``"cylinder"`` or ``"sphere"``.
    radius : float
        [m].
    origin : pinocchio.SE3
        Pose of the shape in its link's frame (a cylinder's axis is its z).
    """

    shape: str
    radius: float
    origin: pin.SE3


@dataclass(frozen=True)
class UrdfJoint:
    """A URDF joint as written: type, parent and child links, axis (in the child's frame).

    Attributes
    ----------
    name, type, parent, child : str
    axis : numpy.ndarray
        (3,) unit axis in the joint (= child link) frame; URDF's default ``(1, 0, 0)``.
    velocity : float or None
        ``<limit velocity>`` [rad/s or m/s], ``None`` without one.
    """

    name: str
    type: str
    parent: str
    child: str
    axis: np.ndarray
    velocity: float | None

    @property
    def movable(self) -> bool:
        """Whether the joint moves (not ``fixed``)."""
        return self.type in MOVABLE


@dataclass(frozen=True)
class UrdfTree:
    """The kinematic tree of a URDF file, as the XML gives it.

    Attributes
    ----------
    path : pathlib.Path
    name : str
        ``<robot name>``.
    root : str
        The root link.
    joints : dict of str to UrdfJoint
        In file order.
    collisions : dict of str to list of Collision
        Each link's cylinder and sphere collision shapes (boxes and meshes are left out).
    links : tuple of str
    """

    path: pathlib.Path
    name: str
    root: str
    joints: dict[str, UrdfJoint]
    collisions: dict[str, list[Collision]]
    links: tuple[str, ...]

    def joint_of(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (``None`` for the root)."""
        for joint in self.joints.values():
            if joint.child == link:
                return joint
        return None

    def children(self, link: str) -> Iterator[UrdfJoint]:
        """Joints whose parent is ``link``, in file order."""
        return (j for j in self.joints.values() if j.parent == link)

    def below(self, joint: str) -> set[str]:
        """Names of the joints downstream of ``joint`` (itself excluded)."""
        out: set[str] = set()
        stack = [self.joints[joint].child]
        while stack:
            for child in self.children(stack.pop()):
                out.add(child.name)
                stack.append(child.child)
        return out

    def movable_chains(self, skip: set[str]) -> list[tuple[str, ...]]:
        """Every root-to-leaf path's movable joints not in ``skip``, without repeats."""
        chains: list[tuple[str, ...]] = []

        def walk(link: str, chain: tuple[str, ...]) -> None:
            children = list(self.children(link))
            if not children and chain and chain not in chains:
                chains.append(chain)
            for joint in children:
                step = chain + (joint.name,) if joint.movable and joint.name not in skip else chain
                walk(joint.child, step)

        walk(self.root, ())
        return [c for c in chains if not any(c != o and o[:len(c)] == c for o in chains)]


def read_urdf(path: pathlib.Path, what: str = "robot") -> UrdfTree:
    """Parse a URDF file's tree (:class:`UrdfTree`); clear errors for bad files.

    Raises
    ------
    RobotModelError
        Missing file, malformed XML, not a ``<robot>``, not exactly one root link.
    """
    if not path.is_file():
        raise RobotModelError(f"{what} URDF not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotModelError(f"{what} URDF {path} is malformed XML: {exc}") from exc
    if root.tag != "robot":
        raise RobotModelError(
            f"{what} URDF {path} is not a URDF: root element is <{root.tag}>, not <robot>")
    links = tuple(str(link.get("name")) for link in root.findall("link"))
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        name = str(element.get("name"))
        parent, child = element.find("parent"), element.find("child")
        if parent is None or child is None:
            raise RobotModelError(f"{what} URDF {path}: joint {name!r} lacks <parent>/<child>")
        axis = _floats(element.find("axis").get("xyz") if element.find("axis") is not None
                       else None, (1.0, 0.0, 0.0), f"joint {name!r} axis")
        norm = float(np.linalg.norm(axis))
        limit = element.find("limit")
        velocity = limit.get("velocity") if limit is not None else None
        joints[name] = UrdfJoint(name, str(element.get("type")), str(parent.get("link")),
                                 str(child.get("link")), axis / norm if norm > 0 else axis,
                                 float(velocity) if velocity is not None else None)
    children = {j.child for j in joints.values()}
    roots = [link for link in links if link not in children]
    if len(roots) != 1:
        raise RobotModelError(f"{what} URDF {path} must have exactly one root link, found "
                              f"{roots}")
    collisions: dict[str, list[Collision]] = {}
    for link in root.findall("link"):
        shapes = []
        for collision in link.findall("collision"):
            geometry = collision.find("geometry")
            for shape in ("cylinder", "sphere"):
                element = geometry.find(shape) if geometry is not None else None
                if element is not None:
                    radius = float(element.get("radius", "nan"))
                    shapes.append(Collision(shape, radius, _origin(
                        collision.find("origin"), f"link {link.get('name')!r} collision")))
        collisions[str(link.get("name"))] = shapes
    return UrdfTree(path, str(root.get("name")), roots[0], joints, collisions, links)


def build_model(path: pathlib.Path, what: str, free_flyer: bool) -> pin.Model:
    """Pinocchio model of a URDF, with a free-flyer root joint or a fixed base."""
    try:
        if free_flyer:
            return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise RobotModelError(f"{what} URDF {path} could not be parsed by Pinocchio: {exc}"
                              ) from exc


def build_visual(model: pin.Model, path: pathlib.Path, package_dirs: list[str]
                 ) -> pin.GeometryModel:
    """Visual geometry of ``model``; an empty model (with a warning) if meshes don't load."""
    try:
        return pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL,
                                     package_dirs=package_dirs)
    except (RuntimeError, ValueError, OSError) as exc:
        warnings.warn(f"visual geometry of {path} not loaded ({exc}); using a model without "
                      "visuals", stacklevel=3)
        return pin.GeometryModel()


def rename_duplicate_frames(model: pin.Model) -> None:
    """Make frame names unique (a URDF may name a fixed joint like its child link).

    ``pinocchio.appendModel`` looks frames up by name; a non-body frame sharing its name with
    another frame gets the suffix ``_<type>`` (e.g. ``gripperStator_FIXED_JOINT``).
    """
    names = [f.name for f in model.frames]
    for i, f in enumerate(model.frames):
        if names.count(f.name) > 1 and f.type != pin.FrameType.BODY:
            model.frames[i].name = f"{f.name}_{f.type.name}"
