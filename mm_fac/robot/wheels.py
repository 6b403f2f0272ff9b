"""The wheels of a base: where they are, their shape, and which forces their contact carries.

A wheel is a rigid rim of radius ``r`` about a hub ``h`` (in B, from the chassis centre of
mass), rolling about its axis ``a`` (a unit vector in B, B's y for an ordinary wheel):

- ``shape = "point"``: the paper's model (section 6): the contact is the fixed point ``h``
  (``r = 0``); a leg length includes the wheel radius;
- ``shape = "disk"``: a thin disk (a cylinder's rim). On ground with the upward normal ``n``,
  its contact is ``c = h - r d``, ``d = (n - (n . a) a) / |n - (n . a) a|`` the direction in
  the wheel's plane closest to ``n``: the contact moves around the rim as the ground tilts
  under it (:mod:`mm_fac.motion.posture`);
- ``shape = "sphere"``: a ball (a caster ball, or a wheel seen as its rim's envelope):
  ``c = h - r n``.

On a plane whose normal lies in the wheel's plane (the ground level across the axle) a disk's
contact is ``h - r n``, the sphere's too; with ``r = 0`` all three are the point ``h``.

What a contact can push with (:attr:`Wheels.kinds`):

- ``"wheel"``: traction ``T`` along the rolling direction and a side force ``L`` across it
  (a driven wheel, whose tyre also resists sideways slip or scrubs in a skid-steer turn);
- ``"caster"``: a passive swivel caster or a ball: the normal force only (it turns to follow
  the motion and rolls freely, so it carries no tangential force);
- ``"omni"``: an omni-wheel (rollers free along its axis): traction only, no side force.

How stiff each contact is (:attr:`Wheels.stiffness`, the ``compliant`` contact model and a
simulator's spring per wheel): ``k_t, k_n, k_l`` [N/m] along traction, normal and side
direction. :func:`default_stiffness` gives the defaults of a robot description's ``[wheels]``
table: ``k_n = m g / (n * 0.01 m)`` (the whole robot's weight sags ``n`` equal springs by
:data:`STATIC_SAG` = 1 cm), ``k_l = 0.5 k_n`` (:data:`LATERAL_RATIO`: a tyre and its
suspension are softer sideways), ``k_t = k_n`` on every contact that carries traction (the
drive shares it equally among the driven wheels). A direction a contact does not carry (a
caster's ``T`` and ``L``, an omni wheel's ``L``) has stiffness 0.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from mm_fac.conventions import GRAVITY
from mm_fac.errors import InputError, RobotModelError

__all__ = ["KINDS", "LATERAL_RATIO", "MIN_WHEELS", "SHAPES", "STATIC_SAG", "Wheels",
           "counter_clockwise", "counter_clockwise_hull", "default_stiffness"]

SHAPES: Final[tuple[str, ...]] = ("point", "disk", "sphere")
"""Wheel shapes: the paper's point contact, a disk (cylinder rim), a ball."""

KINDS: Final[tuple[str, ...]] = ("wheel", "caster", "omni")
"""What a wheel's contact carries: ``wheel`` traction and side force; ``caster`` neither;
``omni`` traction only."""

MIN_WHEELS: Final = 3
"""Fewest ground contacts a base can stand on."""

STATIC_SAG: Final = 0.01
"""Default static sag [m]: the normal stiffness lets the robot's weight sink its ``n`` equal
contact springs by 1 cm (``k_n = m g / (n * STATIC_SAG)``)."""

LATERAL_RATIO: Final = 0.5
"""Default side stiffness over normal stiffness ``k_l / k_n`` [-]."""


def default_stiffness(kinds: Sequence[str], mass: float | None = None,
                      sag: float | None = None) -> np.ndarray:
    """Default contact stiffness (n, 3) [N/m] in ``(T, N, L)`` order (module docstring).

    ``k_n = mass g / (n sag)`` for ``mass`` [kg] the whole robot's and ``sag`` [m] (default
    :data:`STATIC_SAG`; ``g = 9.81`` m/s^2,
    mm_fac.conventions.GRAVITY); ``mass=None``: 1 N/m (only the ratios shape the ``compliant``
    forces). ``k_l = LATERAL_RATIO k_n`` where a
    contact carries ``L``, ``k_t = k_n`` where it carries ``T``, else 0.
    """
    n = len(kinds)
    sag = STATIC_SAG if sag is None else float(sag)
    normal = 1.0 if mass is None else float(mass) * -float(GRAVITY[2]) / (n * sag)
    carries_t = np.array([k in ("wheel", "omni") for k in kinds], dtype=float)
    carries_l = np.array([k == "wheel" for k in kinds], dtype=float)
    return np.column_stack([normal * carries_t, np.full(n, normal),
                            LATERAL_RATIO * normal * carries_l])


def _readonly(values: object, shape: tuple[int, ...] | None = None) -> np.ndarray:
    out = np.array(values, dtype=float, copy=True)
    if shape is not None:
        out = out.reshape(shape)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Wheels:
    """The ground contacts of a base, in the robot's wheel order (counter-clockwise from above).

    Attributes
    ----------
    names : tuple of str
        One name per wheel (``n`` of them, ``n >= 3``).
    hubs : numpy.ndarray
        (n, 3) wheel centres in B, from the chassis centre of mass [m]; for point contacts
        the contact points themselves.
    radii : numpy.ndarray
        (n,) rim radii [m]; 0 for point contacts.
    axes : numpy.ndarray
        (n, 3) unit rolling axes in B (B's y for an ordinary wheel).
    shapes : tuple of str
        Per wheel, one of :data:`SHAPES`.
    kinds : tuple of str
        Per wheel, one of :data:`KINDS`: which contact forces it carries.
    joints : tuple of str or None
        The URDF joint (or link, for a wheel named by its link) each wheel came from; ``None``
        for a contact frame.
    stiffness : numpy.ndarray
        (n, 3) contact spring stiffness ``k_t, k_n, k_l`` [N/m] along traction, normal and side
        direction (the ``compliant`` contact model; the spring a simulator puts at each
        wheel). Finite, ``k_n > 0``, the others ``>= 0``; a direction the contact does not
        carry (:attr:`carries`) is set to 0. Default (``None``): :func:`default_stiffness`
        without a mass (``k_n = 1`` N/m: the ratios only); :func:`mm_fac.robot.model.load_robot`
        gives the robot description's values.
    """

    names: tuple[str, ...]
    hubs: np.ndarray
    radii: np.ndarray
    axes: np.ndarray
    shapes: tuple[str, ...]
    kinds: tuple[str, ...]
    joints: tuple[str | None, ...] = field(default=())
    stiffness: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.names)
        hubs = np.asarray(self.hubs, dtype=float)
        if hubs.shape != (n, 3):
            raise InputError(f"wheel hubs must have shape ({n}, 3), got {hubs.shape}")
        if n < MIN_WHEELS:
            raise RobotModelError(f"a base needs at least {MIN_WHEELS} ground contacts, got {n}"
                                  f" ({list(self.names)})")
        if len(set(self.names)) != n:
            raise RobotModelError(f"wheel names repeat: {list(self.names)}")
        radii = np.asarray(self.radii, dtype=float).reshape(-1)
        axes = np.asarray(self.axes, dtype=float)
        if radii.shape != (n,) or axes.shape != (n, 3):
            raise InputError(f"{n} wheels need radii ({n},) and axes ({n}, 3), got "
                             f"{radii.shape} and {axes.shape}")
        if not (np.all(np.isfinite(hubs)) and np.all(np.isfinite(radii))
                and np.all(radii >= 0)):
            raise InputError("wheel hubs must be finite and radii finite and >= 0")
        norms = np.linalg.norm(axes, axis=1)
        if not np.all(norms > 0):
            raise InputError(f"wheel axes must be non-zero vectors, got {axes}")
        for what, values, allowed in (("shapes", self.shapes, SHAPES),
                                      ("kinds", self.kinds, KINDS)):
            if len(values) != n or any(v not in allowed for v in values):
                raise InputError(f"wheel {what} must be {n} of {allowed}, got {values}")
        point = [s == "point" for s in self.shapes]
        if any(p != (r == 0) for p, r in zip(point, radii, strict=True)):
            raise InputError(f"a point contact has radius 0 and only it: shapes {self.shapes}, "
                             f"radii {radii}")
        joints = tuple(self.joints) if self.joints else (None,) * n
        if len(joints) != n:
            raise InputError(f"{n} wheels need {n} joints (or none), got {len(joints)}")
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "hubs", _readonly(hubs))
        object.__setattr__(self, "radii", _readonly(radii))
        object.__setattr__(self, "axes", _readonly(axes / norms[:, None]))
        object.__setattr__(self, "shapes", tuple(self.shapes))
        object.__setattr__(self, "kinds", tuple(self.kinds))
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "stiffness", self._checked_stiffness())

    def _checked_stiffness(self) -> np.ndarray:
        n = len(self.names)
        if self.stiffness is None:
            return _readonly(default_stiffness(self.kinds))
        stiffness = np.array(self.stiffness, dtype=float)
        if stiffness.shape != (n, 3):
            raise InputError(f"wheel stiffness must have shape ({n}, 3) (k_t, k_n, k_l per "
                             f"wheel), got {stiffness.shape}")
        if not (np.all(np.isfinite(stiffness)) and np.all(stiffness >= 0)
                and np.all(stiffness[:, 1] > 0)):
            raise InputError("wheel stiffness must be finite, >= 0, the normal one > 0 [N/m], "
                             f"got {stiffness.tolist()}")
        carries = np.array([(k in ("wheel", "omni"), k == "wheel") for k in self.kinds],
                           dtype=bool).reshape(n, 2)
        stiffness[:, 0] *= carries[:, 0]
        stiffness[:, 2] *= carries[:, 1]
        return _readonly(stiffness)

    @classmethod
    def points(cls, offsets: np.ndarray, names: Sequence[str] | None = None,
               kinds: Sequence[str] | None = None) -> Wheels:
        """Point contacts at ``offsets`` (n, 3) in B [m] (the paper's model), axes along B's y.

        ``names`` default ``wheel_1..n``; ``kinds`` default every one a ``"wheel"``.
        """
        offsets = np.asarray(offsets, dtype=float)
        if offsets.ndim != 2 or offsets.shape[1] != 3:
            raise InputError(f"wheel offsets must have shape (n, 3), got {offsets.shape}")
        n = offsets.shape[0]
        return cls(names=tuple(names) if names is not None else tuple(
            f"wheel_{i + 1}" for i in range(n)), hubs=offsets, radii=np.zeros(n),
            axes=np.tile([0.0, 1.0, 0.0], (n, 1)), shapes=("point",) * n,
            kinds=tuple(kinds) if kinds is not None else ("wheel",) * n)

    @property
    def n(self) -> int:
        """Number of ground contacts."""
        return len(self.names)

    def __len__(self) -> int:
        return self.n

    @property
    def are_points(self) -> bool:
        """Whether every contact is a fixed point (``r = 0``): the paper's model."""
        return bool(np.all(self.radii == 0))

    @property
    def rest_contacts(self) -> np.ndarray:
        """(n, 3) contact points in B on level ground (B's z up): ``h - r z`` [m]."""
        out = self.hubs - self.radii[:, None] * np.array([0.0, 0.0, 1.0])
        out.flags.writeable = False
        return out

    @functools.cached_property
    def carries(self) -> np.ndarray:
        """(n, 2) bool: whether each contact carries traction ``T`` and side force ``L``.

        Read for every state's constraint rows: made once (read-only).
        """
        out = np.array([(k in ("wheel", "omni"), k == "wheel") for k in self.kinds],
                       dtype=bool).reshape(self.n, 2)
        out.flags.writeable = False
        return out

    def with_stiffness(self, stiffness: np.ndarray) -> Wheels:
        """These wheels with :attr:`stiffness` ``stiffness`` (n, 3) [N/m] (checked as there)."""
        return dataclasses.replace(self, stiffness=stiffness)

    def support_order(self) -> np.ndarray:
        """Indices of the contacts on the support polygon, counter-clockwise from above.

        The convex hull of :attr:`rest_contacts` in B's xy plane (Andrew's monotone chain);
        contacts inside the polygon or on an edge between two others are left out. The
        tip-over axes (force-angle measure) run along its edges.
        """
        return counter_clockwise_hull(self.rest_contacts[:, :2])

    def contact_points(self, normals_body: np.ndarray) -> np.ndarray:
        """Contact points in B for ground normals ``normals_body`` (..., n, 3) given in B.

        ``h - r d`` with ``d`` the rim direction closest to the normal (disk) or the normal
        itself (sphere); the hub for point contacts. Shape (..., n, 3) [m].
        """
        normals = np.asarray(normals_body, dtype=float)
        direction = normals.copy()
        disk = np.array([s == "disk" for s in self.shapes])
        if np.any(disk):
            axes = self.axes[disk]
            projected = normals[..., disk, :] - np.sum(
                normals[..., disk, :] * axes, axis=-1, keepdims=True) * axes
            direction[..., disk, :] = projected / np.linalg.norm(projected, axis=-1,
                                                                 keepdims=True)
        return self.hubs - self.radii[:, None] * direction

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form (:meth:`from_dict` rebuilds it)."""
        return {"names": list(self.names), "hubs": self.hubs.tolist(),
                "radii": self.radii.tolist(), "axes": self.axes.tolist(),
                "shapes": list(self.shapes), "kinds": list(self.kinds),
                "joints": list(self.joints), "stiffness": self.stiffness.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> Wheels:
        """Inverse of :meth:`as_dict` (a dict without ``stiffness`` gets the default)."""
        keys = {"names", "hubs", "radii", "axes", "shapes", "kinds", "joints"}
        if not isinstance(data, dict) or set(data) - {"stiffness"} != keys:
            got = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise InputError(f"wheels need exactly the keys {sorted(keys)}, got {got}")
        return cls(tuple(data["names"]), np.array(data["hubs"]),  # type: ignore[arg-type]
                   np.array(data["radii"]), np.array(data["axes"]),
                   tuple(data["shapes"]), tuple(data["kinds"]),  # type: ignore[arg-type]
                   tuple(data["joints"]),  # type: ignore[arg-type]
                   None if data.get("stiffness") is None
                   else np.array(data["stiffness"], dtype=float))


def counter_clockwise(points_xy: np.ndarray) -> np.ndarray:
    """Indices that order points counter-clockwise around their centroid, from B's x axis.

    The robot's wheel order (mm_fac.conventions): angles in ``[0, 2 pi)`` measured from the
    forward axis, so the paper's four wheels come front-left, rear-left, rear-right,
    front-right.
    """
    points = np.asarray(points_xy, dtype=float)
    centre = points.mean(axis=0)
    angles = np.mod(np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0]),
                    2.0 * math.pi)
    return np.argsort(angles, kind="stable")


def counter_clockwise_hull(points_xy: np.ndarray) -> np.ndarray:
    """Indices of the convex hull's vertices, counter-clockwise, in :func:`counter_clockwise` order.

    Collinear points on an edge are dropped. Raises :class:`RobotModelError` when the points
    span no area (all on one line): such a base cannot stand.
    """
    points = np.asarray(points_xy, dtype=float)
    order = sorted(range(len(points)), key=lambda i: (points[i, 0], points[i, 1]))
    scale = max(float(np.ptp(points[:, 0])), float(np.ptp(points[:, 1])), 1e-12)

    def turn(o: int, a: int, b: int) -> float:
        return float((points[a, 0] - points[o, 0]) * (points[b, 1] - points[o, 1])
                     - (points[a, 1] - points[o, 1]) * (points[b, 0] - points[o, 0]))

    hull: list[int] = []
    for sweep in (order, order[::-1]):
        start = len(hull)
        for i in sweep:
            while len(hull) >= start + 2 and turn(hull[-2], hull[-1], i) <= 1e-12 * scale**2:
                hull.pop()
            hull.append(i)
        hull.pop()
    if len(hull) < 3:
        raise RobotModelError(f"the wheel contacts {points.tolist()} span no area: a base "
                              "needs three contacts not on one line")
    ranked = {int(i): rank for rank, i in enumerate(counter_clockwise(points))}
    first = min(range(len(hull)), key=lambda k: ranked[hull[k]])
    return np.array(hull[first:] + hull[:first], dtype=int)
