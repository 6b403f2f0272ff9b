r"""Force-angle tip-over stability (Papadopoulos & Rey 2000, the paper's ref. [4]).

The support polygon is the convex hull of the contact points, its ``k`` vertices
counter-clockwise seen from above (:meth:`mm_fac.robot.wheels.Wheels.support_order`: ``k = n``
for a convex layout such as the paper's four wheels; a contact inside the polygon or on an edge
between two others is no vertex); edge ``i`` is the tip-over axis from vertex ``i`` to
vertex ``i+1``. The functions here take the vertices, in that order. With ``p_c`` the whole
robot's centre of mass and ``(f_r, n_r)`` the net force and moment about ``p_c`` of gravity,
inertia and the arm — the negative of the required contact wrench ``D`` moved to ``p_c`` — for
each axis ``a_i``:

.. math::

    l_i = (1 - \hat a_i \hat a_i^T)(p_{i+1} - p_c), \quad
    f_i = (1 - \hat a_i \hat a_i^T) f_r, \quad n_i = \hat a_i \hat a_i^T n_r,

    f_i^* = f_i + \frac{\hat l_i \times n_i}{\|l_i\|}, \quad
    \theta_i = \sigma_i \arccos(\hat f_i^* \cdot \hat l_i), \quad
    \sigma_i = \operatorname{sign}\big((\hat l_i \times f_i^*) \cdot \hat a_i\big),

and the measure is ``beta = min_i(theta_i) * ||f_r||`` [N rad]; positive is stable. As ``f_i^*``
is linear in ``(f_r, n_r)``, hence affine in the control, "every ``theta_i > 0``" is ``k``
linear inequalities ``G u <= h`` counted on the FAC grid like the contact constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.physics.dynamics import Wrench
from mm_fac.vectors import cross, cross_rows


@dataclass(frozen=True)
class TipoverAxes:
    """Tip-over geometry at one state, all in W.

    Attributes
    ----------
    com : np.ndarray
        (3,) the whole robot's centre of mass [m].
    axes : np.ndarray
        (k, 3) unit tip-over axes ``a_i`` (support polygon vertex i -> i+1).
    levers : np.ndarray
        (k, 3) lever vectors ``l_i`` from the CoM to each axis, perpendicular to it [m].
    """

    com: np.ndarray
    axes: np.ndarray
    levers: np.ndarray


def tipover_axes(contact_points: np.ndarray, com: np.ndarray) -> TipoverAxes:
    """Axes ``a_i`` and levers ``l_i`` of the support polygon, its vertices (k, 3) in CCW order."""
    nxt = np.roll(contact_points, -1, axis=0)
    edges = nxt - contact_points
    axes = edges / np.linalg.norm(edges, axis=1, keepdims=True)
    rel = nxt - com
    levers = rel - np.sum(rel * axes, axis=1, keepdims=True) * axes
    return TipoverAxes(com=np.asarray(com, float), axes=axes, levers=levers)


def net_wrench_at_com(required: Wrench, chassis_com: np.ndarray, com: np.ndarray) -> Wrench:
    """Net force and moment of gravity and inertia about ``com``: ``-D`` moved there (affine)."""
    offset = np.asarray(chassis_com, float) - np.asarray(com, float)

    def moved(wrench6: np.ndarray) -> np.ndarray:
        force, moment = wrench6[:3], wrench6[3:]
        shift = cross(offset if force.ndim == 1 else offset[:, None], force)
        return -np.concatenate([force, moment + shift])

    return Wrench(moved(required.offset), moved(required.gain))


def equivalent_forces(geometry: TipoverAxes, net: np.ndarray) -> np.ndarray:
    """``f_i^*`` for each of the ``k`` axes: (k, 3) for a (6,) net wrench, (k, 3, j) for (6, j)."""
    force, moment = net[:3], net[3:]
    axes, levers = geometry.axes, geometry.levers
    lengths = np.linalg.norm(levers, axis=1)
    unit_l = levers / lengths[:, None]
    along_f = np.tensordot(axes, force, axes=(1, 0))  # (k,) or (k, j): a_i . f
    along_n = np.tensordot(axes, moment, axes=(1, 0))
    if force.ndim == 1:
        f_perp = force[None, :] - along_f[:, None] * axes
        couple = along_n[:, None] * cross_rows(unit_l, axes) / lengths[:, None]
        return f_perp + couple
    f_perp = force[None, :, :] - along_f[:, None, :] * axes[:, :, None]
    couple = (along_n[:, None, :] * cross_rows(unit_l, axes)[:, :, None]
              / lengths[:, None, None])
    return f_perp + couple


def tipover_angles(geometry: TipoverAxes, net: np.ndarray) -> np.ndarray:
    """Signed angles ``theta_i`` [rad] for a (6,) net wrench at the CoM, shape (k,)."""
    angles = np.empty(len(geometry.axes))
    for i, f_star in enumerate(equivalent_forces(geometry, net)):
        unit_l = geometry.levers[i] / np.linalg.norm(geometry.levers[i])
        norm = np.linalg.norm(f_star)
        if norm == 0.0:
            angles[i] = 0.0
            continue
        cosine = np.clip(f_star @ unit_l / norm, -1.0, 1.0)
        sign = np.sign(cross(unit_l, f_star) @ geometry.axes[i])
        angles[i] = (1.0 if sign >= 0 else -1.0) * np.arccos(cosine)
    return angles


def tipover_margin(geometry: TipoverAxes, net: np.ndarray) -> float:
    """Force-angle measure ``min_i(theta_i) * ||f_r||`` [N rad]; > 0 is stable."""
    return float(np.min(tipover_angles(geometry, net)) * np.linalg.norm(net[:3]))


def tipover_constraints(geometry: TipoverAxes, net: Wrench) -> tuple[np.ndarray, np.ndarray]:
    """``G u <= h`` for "every ``theta_i >= 0``": ``-(l_i x f_i^*(u)) . a_i <= 0``."""
    f_offset = equivalent_forces(geometry, net.offset)  # (k, 3)
    f_gain = equivalent_forces(geometry, net.gain)  # (k, 3, n_u)
    rows_g, rows_h = [], []
    for i in range(len(geometry.axes)):
        unit_l = geometry.levers[i] / np.linalg.norm(geometry.levers[i])
        direction = cross(geometry.axes[i], unit_l)  # (l x f) . a == f . (a x l)
        rows_g.append(-(direction @ f_gain[i]))
        rows_h.append(direction @ f_offset[i])
    return np.array(rows_g), np.array(rows_h)


# ----------------------------------------------------------------------------------------------
# many states at once (leading axis k; p support polygon vertices), same formulas


def _cross_last(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def tipover_axes_batch(contact_points: np.ndarray, com: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tipover_axes` of ``k`` states: axes and levers (k, p, 3) from (k, p, 3), (k, 3)."""
    nxt = np.roll(contact_points, -1, axis=1)
    edges = nxt - contact_points
    axes = edges / np.linalg.norm(edges, axis=2, keepdims=True)
    rel = nxt - com[:, None, :]
    levers = rel - np.sum(rel * axes, axis=2, keepdims=True) * axes
    return axes, levers


def net_wrench_at_com_batch(offsets: np.ndarray, gains: np.ndarray, chassis_com: np.ndarray,
                            com: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`net_wrench_at_com` of ``k`` states: ``-D`` (k, 6), (k, 6, n_u) moved to ``com``."""
    shift = chassis_com - com  # (k, 3)
    off_force, gain_force = offsets[:, :3], gains[:, :3]
    net_offset = -np.concatenate([off_force, offsets[:, 3:] + _cross_last(shift, off_force)],
                                 axis=1)
    gain_shift = _cross_last(shift[:, None, :], gain_force.transpose(0, 2, 1)).transpose(0, 2, 1)
    net_gain = -np.concatenate([gain_force, gains[:, 3:] + gain_shift], axis=1)
    return net_offset, net_gain


def tipover_constraints_batch(axes: np.ndarray, levers: np.ndarray, net_offsets: np.ndarray,
                              net_gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tipover_constraints` of ``k`` states: ``G`` (k, p, n_u) and ``h`` (k, p).

    ``axes``, ``levers`` (k, p, 3) of :func:`tipover_axes_batch`, the net wrenches (k, 6) and
    (k, 6, n_u) of :func:`net_wrench_at_com_batch`.
    """
    net = np.concatenate([net_offsets[:, :, None], net_gains], axis=2)  # (k, 6, 1 + n_u)
    force, moment = net[:, :3], net[:, 3:]
    lengths = np.linalg.norm(levers, axis=2)  # (k, p)
    unit_l = levers / lengths[..., None]
    along_f = np.einsum("kij,kjc->kic", axes, force)  # (k, p, 1 + n_u)
    along_n = np.einsum("kij,kjc->kic", axes, moment)
    f_perp = force[:, None, :, :] - along_f[:, :, None, :] * axes[..., None]
    couple = (along_n[:, :, None, :] * _cross_last(unit_l, axes)[..., None]
              / lengths[:, :, None, None])
    f_star = f_perp + couple  # (k, p, 3, 1 + n_u)
    direction = _cross_last(axes, unit_l)  # (l x f) . a == f . (a x l)
    rows = np.einsum("kij,kijc->kic", direction, f_star)
    return -rows[:, :, 1:], rows[:, :, 0]
