r"""Static and energy stability margins of a support polygon (pure numpy).

The support polygon's vertices are the contact points ``p_0 .. p_{k-1}`` (k, 3) in W in
support order (:meth:`mm_fac.robot.wheels.Wheels.support_order`: counter-clockwise seen from
above), edge ``i`` from ``p_i`` to ``p_{i+1}``, as in :mod:`mm_fac.physics.tipover`. ``c`` is
the whole robot's centre of mass (3,).

**Static stability margin** (SSM; McGhee & Frank 1968, "On the stability properties of
quadruped creeping gaits"). The support plane is the least-squares plane of the vertices
(the exact plane for three contacts or coplanar ones), unit normal ``n`` (``n_z > 0``); the
polygon is the vertices projected orthogonally onto it. The CoM is projected onto the plane
*along the net force* ``f`` (gravity alone at rest; gravity + inertia with motion, the force
``f_r`` of the force-angle measure, so the arm's reaction is in it):

.. math::

    q = c + t f, \quad t = \frac{n \cdot (\bar p - c)}{n \cdot f},

and ``SSM = min_i  (n x e_i / |e_i|) . (q - p_i)`` [m], the signed distance from ``q`` to the
edge lines, positive inside (``n x e_i`` points into a CCW polygon). Inside the polygon this is
the least distance to its edges; outside it is negative (minus the distance to the nearest
violated edge line, a lower bound of the Euclidean distance to the polygon, in magnitude).

**Normalised energy stability margin** (NESM; Hirose, Tsukagoshi & Yoneda 1998, "Normalized
energy stability margin: generalized stability criterion for walking vehicles", eq. 4). The
robot rotates about edge ``i`` (unit axis ``a_i``) until its CoM is in the vertical plane
through the edge; the CoM's rise is

.. math::

    h_i = |R_i| (1 - \cos\theta_i) \cos\psi_i,

``R_i = (1 - a_i a_i^T)(c - p_i)`` the vector from the axis to the CoM, ``psi_i`` the edge's
inclination to the horizontal, ``theta_i`` the angle of ``R_i`` to the vertical plane's upward
direction perpendicular to the axis. Derived here from the geometry, not taken as given: the
CoM moves on a circle of radius ``|R_i|`` in the plane normal to ``a_i``; the upward
direction in that plane is ``w_i = (z - a_{iz} a_i) / cos psi_i`` (``|z - a_{iz} a_i| =
sqrt(1 - a_{iz}^2) = cos psi_i``), so the CoM's height above the axis point is ``R_i . z =
|R_i| cos(theta_i) cos(psi_i)`` and its highest, over the edge, ``|R_i| cos psi_i``: the
difference is the formula, evaluated as ``|R_i| cos psi_i - R_i . z``. The functions take an
"up" direction, default ``z``; with the net force ``f`` (``up = -f / |f|``) it is the margin
in the field of gravity and inertia. ``NESM = min_i h_i`` [m]; an edge whose vertical plane the
CoM is already beyond (``R_i . (up x a_i) < 0``) counts as ``-h_i``, so that the margin is
negative outside as the SSM is.

**Tipping energy** ``E_i = m g h_i`` [J] (Messuri & Klein 1985's energy stability margin,
``ESM = m g NESM``): the work to tip the robot over edge ``i``; with the net force, ``|f| h_i``.
"""

from __future__ import annotations

import numpy as np

from mm_fac.conventions import GRAVITY

_UP = np.array([0.0, 0.0, 1.0])
G_NORM = float(np.linalg.norm(GRAVITY))
"""``g`` [m/s^2]."""


def _direction(vector: np.ndarray | None, default: np.ndarray) -> np.ndarray:
    v = default if vector is None else np.asarray(vector, float)
    norm = np.linalg.norm(v)
    if norm == 0.0:
        raise ValueError("a direction must be nonzero")
    return v / norm


def support_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane of the support vertices: a point (their mean) and the unit normal.

    The normal is the right singular vector of the centred vertices with the least singular
    value, pointing up (``n_z >= 0``).
    """
    points = np.asarray(points, float)
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre)[2][-1]
    if normal[2] < 0:
        normal = -normal
    return centre, normal / np.linalg.norm(normal)


def projected_com(points: np.ndarray, com: np.ndarray,
                  force: np.ndarray | None = None) -> np.ndarray:
    """The CoM projected along ``force`` (default gravity) onto the support plane (3,)."""
    centre, normal = support_plane(points)
    com = np.asarray(com, float)
    f = _direction(force, GRAVITY)
    along = normal @ f
    if abs(along) < 1e-12:
        raise ValueError("the net force is parallel to the support plane")
    return com + (normal @ (centre - com)) / along * f


def edge_distances(points: np.ndarray, com: np.ndarray,
                   force: np.ndarray | None = None) -> np.ndarray:
    """Signed distances [m] (k,) of the projected CoM to each edge line, > 0 inside."""
    points = np.asarray(points, float)
    centre, normal = support_plane(points)
    flat = points - np.outer((points - centre) @ normal, normal)
    q = projected_com(points, com, force)
    edges = np.roll(flat, -1, axis=0) - flat
    inward = np.cross(normal, edges)
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    return np.sum(inward * (q - flat), axis=1)


def static_stability_margin(points: np.ndarray, com: np.ndarray,
                            force: np.ndarray | None = None) -> float:
    """SSM [m]: least signed distance of the CoM's projection along ``force`` to the edges."""
    return float(np.min(edge_distances(points, com, force)))


def energy_heights(points: np.ndarray, com: np.ndarray,
                   up: np.ndarray | None = None) -> np.ndarray:
    """Per-edge CoM rise ``h_i`` [m] (k,) to tip over edge ``i``; negative past its plane.

    ``up`` is the direction the rise is measured along (default ``z``; ``-f`` for a net
    force ``f``).
    """
    points = np.asarray(points, float)
    com = np.asarray(com, float)
    z = _direction(up, _UP)
    nxt = np.roll(points, -1, axis=0)
    axes = nxt - points
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    rel = com - points
    radial = rel - np.sum(rel * axes, axis=1, keepdims=True) * axes  # R_i
    cos_psi = np.sqrt(np.clip(1.0 - (axes @ z) ** 2, 0.0, 1.0))
    rise = np.linalg.norm(radial, axis=1) * cos_psi - radial @ z
    inward = np.cross(z, axes)  # into a CCW polygon, horizontal
    outside = np.sum(radial * inward, axis=1) < 0
    return np.where(outside, -rise, rise)


def normalized_energy_stability_margin(points: np.ndarray, com: np.ndarray,
                                       up: np.ndarray | None = None) -> float:
    """NESM [m]: ``min_i h_i`` (Hirose et al. 1998)."""
    return float(np.min(energy_heights(points, com, up)))


def tipping_energies(points: np.ndarray, com: np.ndarray, mass: float,
                     force: np.ndarray | None = None) -> np.ndarray:
    """Per-edge tipping energy [J] (k,): ``m g h_i``, or ``|f| h_i`` along a net force ``f``."""
    if force is None:
        return mass * G_NORM * energy_heights(points, com)
    force = np.asarray(force, float)
    return float(np.linalg.norm(force)) * energy_heights(points, com, -force)


def tipping_energy(points: np.ndarray, com: np.ndarray, mass: float,
                   force: np.ndarray | None = None) -> float:
    """Tipping energy [J]: ``m g NESM`` (the energy stability margin), or ``|f| NESM``."""
    return float(np.min(tipping_energies(points, com, mass, force)))
