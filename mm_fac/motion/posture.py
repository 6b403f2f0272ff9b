r"""The base's 6D pose on a terrain: z, roll and pitch from (x, y, heading) (paper section 2).

Two methods:

- ``closed-form``: the paper's linearised solution (eq. 7-15, errata fixed as listed in
  mm_fac.conventions): the rotation is linearised in roll and pitch and the terrain in a
  plane through ``g(x, y)`` at the chassis centre; the four contact equations (eq. 8) are
  solved in the least-squares sense. With equal leg lengths this is eq. 15.
- ``exact``: eq. 3 with the full rotation ``R = Rz(heading) Ry(pitch) Rx(roll)``. A rigid
  chassis on a curved surface cannot touch with all four wheels, so ``(z, roll, pitch)``
  minimise the sum of squared wheel gaps ``gap_i = c_iz - g(c_ix, c_iy)``, with the contact
  point ``c_i = p + R o_i`` for the wheel offset ``o_i`` in B. Solved by Newton's method on
  the gradient of that sum.

The derivatives of the exact solution with respect to ``(x, y, heading)`` (first and second,
needed for accelerations) follow from the implicit function theorem applied to the
optimality condition ``F(q, p) = d/dq (1/2 sum gap_i^2) = 0`` with ``q = (z, roll, pitch)``,
``p = (x, y, heading)``:

.. math::

    F_q Q + F_p = 0, \qquad
    F_q Q_{ab} + W_a^T \nabla^2 F\, W_b = 0, \quad W = [Q; I].

CasADi differentiates the residual symbolically; the terrain enters through its jet (height
and derivatives to order 3) at the contact points, as a local cubic Taylor polynomial that is
exact to the order needed at the evaluation point.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from mm_fac.errors import InputError, PostureError
from mm_fac.robot.wheels import Wheels
from mm_fac.world.terrain import Terrain

METHODS = ("exact", "closed-form")
_QUADRATIC_STOP = 1e-6  # Newton converges quadratically: after such a step the error is ~1e-12
_MAX_ITER = 40


@dataclass(frozen=True)
class Posture:
    """Full pose of the base on a terrain, for an array of poses of shape ``S``.

    Attributes
    ----------
    x, y, heading : np.ndarray
        Horizontal position of the chassis CoM [m] and heading [rad], shape ``S``.
    z, roll, pitch : np.ndarray
        CoM height [m], roll and pitch [rad] (see mm_fac.conventions), shape ``S``.
    contacts : np.ndarray
        Wheel contact points in W [m], shape ``S + (4, 3)``, wheel order of mm_fac.conventions.
    gaps : np.ndarray
        Height of each contact point above the terrain [m], shape ``S + (4,)``.
    method : str
        ``"exact"`` or ``"closed-form"``.
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    z: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    contacts: np.ndarray
    gaps: np.ndarray
    method: str

    @property
    def rotation(self) -> np.ndarray:
        """Rotation B -> W, shape ``S + (3, 3)``."""
        return rotation_matrix(heading=self.heading, roll=self.roll, pitch=self.pitch)


@dataclass(frozen=True)
class PostureDerivatives:
    """Exact posture ``q = (z, roll, pitch)`` and its derivatives w.r.t. ``p = (x, y, heading)``.

    Attributes
    ----------
    value : np.ndarray
        ``(z, roll, pitch)`` [m, rad, rad], shape ``S + (3,)``.
    jacobian : np.ndarray
        ``dq_i / dp_a``, shape ``S + (3, 3)``.
    hessian : np.ndarray
        ``d^2 q_i / dp_a dp_b``, shape ``S + (3, 3, 3)``, symmetric in the last two axes.
    posture : Posture
        The exact posture these derivatives belong to.
    """

    posture: Posture
    value: np.ndarray
    jacobian: np.ndarray
    hessian: np.ndarray

    def at(self, index: int) -> PostureDerivatives:
        """The derivatives of one pose of a 1-D batch."""
        return PostureDerivatives(self.posture_at(index), self.value[index],
                                  self.jacobian[index], self.hessian[index])

    def posture_at(self, index: int) -> Posture:
        """The posture of one pose of a 1-D batch (scalar fields)."""
        pose = self.posture
        return Posture(*(np.asarray(getattr(pose, name))[index] for name in (
            "x", "y", "heading", "z", "roll", "pitch", "contacts", "gaps")), method=pose.method)


def rotation_matrix(*, heading: ArrayLike, roll: ArrayLike, pitch: ArrayLike) -> np.ndarray:
    """``R = Rz(heading) @ Ry(pitch) @ Rx(roll)``, mapping B to W; shape ``S + (3, 3)``.

    The angles come in the pose's order ``(heading, roll, pitch)``, as in :func:`contact_points`.
    """
    h, p, r = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (heading, pitch, roll)))
    ch, sh, cp, sp, cr, sr = np.cos(h), np.sin(h), np.cos(p), np.sin(p), np.cos(r), np.sin(r)
    rot = np.empty(h.shape + (3, 3))
    rot[..., 0, 0] = ch * cp
    rot[..., 0, 1] = ch * sp * sr - sh * cr
    rot[..., 0, 2] = ch * sp * cr + sh * sr
    rot[..., 1, 0] = sh * cp
    rot[..., 1, 1] = sh * sp * sr + ch * cr
    rot[..., 1, 2] = sh * sp * cr - ch * sr
    rot[..., 2, 0] = -sp
    rot[..., 2, 1] = cp * sr
    rot[..., 2, 2] = cp * cr
    return rot


def point_offsets(wheels: Wheels | ArrayLike) -> np.ndarray:
    """(n, 3) fixed contact points in B of point-contact wheels (or an array of them) [m]."""
    if isinstance(wheels, Wheels):
        if not wheels.are_points:
            raise NotImplementedError("rim contacts (wheels of radius > 0) are not solved yet")
        return np.asarray(wheels.hubs)
    return np.asarray(wheels, dtype=float)


def contact_points(
    x: ArrayLike, y: ArrayLike, z: ArrayLike, *, heading: ArrayLike, roll: ArrayLike,
    pitch: ArrayLike, wheel_offsets: Wheels | np.ndarray,
) -> np.ndarray:
    """Wheel contact points in W, ``c_i = p + R o_i`` (eq. 3); shape ``S + (4, 3)`` [m]."""
    wheel_offsets = point_offsets(wheel_offsets)
    rot = rotation_matrix(heading=heading, roll=roll, pitch=pitch)
    centre = np.stack(np.broadcast_arrays(*(np.asarray(a, float) for a in (x, y, z))), axis=-1)
    return centre[..., None, :] + np.einsum("...jk,ik->...ij", rot, wheel_offsets)


def _validate(
    x: ArrayLike, y: ArrayLike, heading: ArrayLike, wheel_offsets: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    arrays = []
    for name, value in (("x", x), ("y", y), ("heading", heading)):
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite, got {value!r}")
        arrays.append(arr)
    offsets = point_offsets(wheel_offsets)
    if offsets.shape != (4, 3):
        raise InputError(f"wheel_offsets must have shape (4, 3), got {offsets.shape}")
    xb, yb, hb = np.broadcast_arrays(*arrays)
    return xb, yb, hb, offsets


def closed_form(
    terrain: Terrain, wheel_offsets: ArrayLike, x: ArrayLike, y: ArrayLike, heading: ArrayLike
) -> Posture:
    r"""Linearised posture, eq. 7-15 (errata fixed), as a least-squares solve of eq. 8.

    With the rotation linearised, ``R o ~ Rz(heading) (o + (roll, pitch, 0) x o)``, and the
    terrain linearised at the chassis centre (eq. 7 with ``k3 = g(x, y)``), each wheel gives

    .. math::

        z + \mathrm{roll}\,(o_y + k_l o_z) - \mathrm{pitch}\,(o_x + k_f o_z)
        = g - o_z + k_f o_x + k_l o_y,

    with ``k_f = g_x cos(heading) + g_y sin(heading)`` the slope along the heading and
    ``k_l = -g_x sin(heading) + g_y cos(heading)`` the slope to the left.
    """
    xb, yb, hb, offsets = _validate(x, y, heading, wheel_offsets)
    z, roll, pitch = _closed_form_solution(terrain, offsets, xb, yb, hb)
    return _posture(terrain, offsets, xb, yb, hb, z, roll, pitch, "closed-form")



def _closed_form_solution(terrain: Terrain, offsets: np.ndarray, xb: np.ndarray, yb: np.ndarray,
                          hb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z, roll, pitch)`` of eq. 8 by least squares (see :func:`closed_form`)."""
    jet = terrain.jet(xb, yb)
    g, gx, gy = jet[..., 0], jet[..., 1], jet[..., 2]
    ch, sh = np.cos(hb), np.sin(hb)
    k_f = gx * ch + gy * sh
    k_l = -gx * sh + gy * ch
    ox, oy, oz = offsets[:, 0], offsets[:, 1], offsets[:, 2]
    matrix = np.empty(xb.shape + (4, 3))
    matrix[..., 0] = 1.0
    matrix[..., 1] = oy + k_l[..., None] * oz
    matrix[..., 2] = -(ox + k_f[..., None] * oz)
    rhs = g[..., None] - oz + k_f[..., None] * ox + k_l[..., None] * oy
    solution = (np.linalg.pinv(matrix) @ rhs[..., None])[..., 0]
    z, roll, pitch = solution[..., 0], solution[..., 1], solution[..., 2]
    return z, roll, pitch


def _posture(
    terrain: Terrain, offsets: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray,
    z: np.ndarray, roll: np.ndarray, pitch: np.ndarray, method: str,
) -> Posture:
    contacts = contact_points(x, y, z, heading=heading, roll=roll, pitch=pitch,
                              wheel_offsets=offsets)
    gaps = contacts[..., 2] - terrain.height(contacts[..., 0], contacts[..., 1])
    return Posture(x, y, heading, z, roll, pitch, contacts, gaps, method)


_PACKED = 66  # q (3), p (3), offsets (4x3), jets (4x10), anchors (4x2), column-major


@lru_cache(maxsize=1)
def _residual_functions() -> tuple[ca.Function, ca.Function]:
    """CasADi functions of one packed pose: (gaps, F, F_q) and (F_w, F_ww), w = (q, p).

    One packed input vector keeps CasADi's per-call overhead small (the planner calls these
    for every candidate state).
    """
    packed = ca.SX.sym("packed", _PACKED)
    q, p = packed[0:3], packed[3:6]
    offsets = ca.reshape(packed[6:18], 4, 3)
    jets = ca.reshape(packed[18:58], 4, 10)
    anchors = ca.reshape(packed[58:66], 4, 2)
    z, roll, pitch = q[0], q[1], q[2]
    x, y, heading = p[0], p[1], p[2]
    ch, sh, cp, sp = ca.cos(heading), ca.sin(heading), ca.cos(pitch), ca.sin(pitch)
    cr, sr = ca.cos(roll), ca.sin(roll)
    rot = ca.vertcat(
        ca.horzcat(ch * cp, ch * sp * sr - sh * cr, ch * sp * cr + sh * sr),
        ca.horzcat(sh * cp, sh * sp * sr + ch * cr, sh * sp * cr - ch * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )
    gaps = []
    for i in range(4):
        c = ca.vertcat(x, y, z) + rot @ offsets[i, :].T
        dx, dy = c[0] - anchors[i, 0], c[1] - anchors[i, 1]
        j = [jets[i, k] for k in range(10)]
        height = (j[0] + j[1] * dx + j[2] * dy
                  + 0.5 * (j[3] * dx**2 + 2 * j[4] * dx * dy + j[5] * dy**2)
                  + (j[6] * dx**3 + 3 * j[7] * dx**2 * dy + 3 * j[8] * dx * dy**2
                     + j[9] * dy**3) / 6.0)
        gaps.append(c[2] - height)
    gap = ca.vertcat(*gaps)
    objective = 0.5 * ca.dot(gap, gap)
    optimality = ca.gradient(objective, q)
    w = ca.vertcat(q, p)
    f_w = ca.jacobian(optimality, w)
    f_ww = ca.vertcat(*[ca.vec(ca.hessian(optimality[k], w)[0]).T for k in range(3)])
    newton = ca.Function("posture_newton", [packed],
                         [ca.vertcat(gap, optimality, ca.vec(f_w[:, :3]))])
    # common subexpressions merged: a third fewer operations, the same values
    derivs = ca.Function("posture_derivs", [packed], [ca.vertcat(ca.vec(f_w), ca.vec(f_ww))],
                         {"cse": True})
    return newton, derivs


@lru_cache(maxsize=64)
def _mapped(which: int, n: int) -> ca.Function:
    fun = _residual_functions()[which]
    return fun if n == 1 else fun.map(n)


def _evaluate(which: int, terrain: Terrain, offsets: np.ndarray, q: np.ndarray,
              p: np.ndarray) -> np.ndarray:
    """Evaluate a residual function for poses ``q, p`` of shape (n, 3); output (k, n).

    The terrain jet is taken at the current contact points (which raises off a map).
    """
    n = q.shape[0]
    contacts = contact_points(p[:, 0], p[:, 1], q[:, 0], heading=p[:, 2], roll=q[:, 1],
                              pitch=q[:, 2], wheel_offsets=offsets)
    jets = terrain.jet(contacts[..., 0], contacts[..., 1])  # (n, 4, 10)
    packed = np.empty((_PACKED, n))
    packed[0:3] = q.T
    packed[3:6] = p.T
    packed[6:18] = offsets.ravel(order="F")[:, None]
    packed[18:58] = jets.transpose(2, 1, 0).reshape(40, n)
    packed[58:66] = contacts[..., :2].transpose(2, 1, 0).reshape(8, n)
    return np.asarray(_mapped(which, n)(packed)).reshape(-1, n)


def _solve_exact(terrain: Terrain, offsets: np.ndarray, p: np.ndarray,
                 q0: np.ndarray) -> np.ndarray:
    q = q0.copy()
    n = q.shape[0]
    for _ in range(_MAX_ITER):
        out = _evaluate(0, terrain, offsets, q, p)
        f = out[4:7].T  # (n, 3)
        jac = out[7:16].T.reshape(n, 3, 3).transpose(0, 2, 1)  # column-major vec -> (n, 3, 3)
        step = np.linalg.solve(jac, f[..., None])[..., 0]
        q -= step
        if np.max(np.abs(step)) < _QUADRATIC_STOP:
            return q
    worst = int(np.argmax(np.max(np.abs(step), axis=-1)))
    raise PostureError(
        f"exact posture did not converge at x={p[worst, 0]:.6g} m, y={p[worst, 1]:.6g} m, "
        f"heading={p[worst, 2]:.6g} rad (last step {np.max(np.abs(step[worst])):.3g})"
    )


def exact(
    terrain: Terrain, wheel_offsets: ArrayLike, x: ArrayLike, y: ArrayLike, heading: ArrayLike
) -> Posture:
    """Exact posture: least-squares solution of eq. 3 with the full rotation.

    Parameters
    ----------
    terrain : Terrain
        The ground ``z = g(x, y)``.
    wheel_offsets : array (4, 3)
        Wheel contact points in B from the chassis CoM [m], wheel order of mm_fac.conventions.
    x, y, heading : array_like
        Chassis CoM horizontal position [m] and heading [rad]; broadcast together.

    Raises
    ------
    PostureError
        If Newton's method does not converge.
    OutOfMapError
        If a wheel leaves an elevation map.
    """
    xb, yb, hb, offsets = _validate(x, y, heading, wheel_offsets)
    z0, roll0, pitch0 = _closed_form_solution(terrain, offsets, xb, yb, hb)
    p = np.stack([xb.ravel(), yb.ravel(), hb.ravel()], axis=-1)
    q0 = np.stack([np.ravel(z0), np.ravel(roll0), np.ravel(pitch0)], axis=-1)
    q = _solve_exact(terrain, offsets, p, q0) if p.shape[0] else q0
    shape = xb.shape
    z, roll, pitch = (q[:, k].reshape(shape) for k in range(3))
    return _posture(terrain, offsets, xb, yb, hb, z, roll, pitch, "exact")


def solve(
    terrain: Terrain, wheel_offsets: ArrayLike, x: ArrayLike, y: ArrayLike, heading: ArrayLike,
    method: str = "exact",
) -> Posture:
    """Posture by ``method`` (``"exact"`` or ``"closed-form"``); see :func:`exact`."""
    if method == "exact":
        return exact(terrain, wheel_offsets, x, y, heading)
    if method == "closed-form":
        return closed_form(terrain, wheel_offsets, x, y, heading)
    raise InputError(f"method must be one of {METHODS}, got {method!r}")


def derivatives(
    terrain: Terrain, wheel_offsets: ArrayLike, x: ArrayLike, y: ArrayLike, heading: ArrayLike
) -> PostureDerivatives:
    """Exact ``(z, roll, pitch)`` and its first and second derivatives w.r.t. ``(x, y, heading)``.

    Implicit function theorem on the optimality condition of the exact solve (module
    docstring); exact up to the solver tolerance, including on curved terrain where the
    wheel gaps are not zero.
    """
    posture = exact(terrain, wheel_offsets, x, y, heading)
    offsets = point_offsets(wheel_offsets)
    shape = posture.z.shape
    p = np.stack([posture.x.ravel(), posture.y.ravel(), posture.heading.ravel()], axis=-1)
    q = np.stack([posture.z.ravel(), posture.roll.ravel(), posture.pitch.ravel()], axis=-1)
    n = q.shape[0]
    out = _evaluate(1, terrain, offsets, q, p)
    f_w = out[:18].T.reshape(n, 6, 3).transpose(0, 2, 1)  # (n, 3, 6)
    f_ww = out[18:].T.reshape(n, 36, 3).transpose(0, 2, 1).reshape(n, 3, 6, 6)  # symmetric
    f_q, f_p = f_w[..., :3], f_w[..., 3:]
    jac = -np.linalg.solve(f_q, f_p)  # (n, 3, 3)
    w = np.concatenate([jac, np.broadcast_to(np.eye(3), jac.shape)], axis=1)  # (n, 6, 3)
    curvature = np.einsum("nia,nkij,njb->nkab", w, f_ww, w)  # (n, 3, 3, 3)
    hess = -np.linalg.solve(f_q, curvature.reshape(n, 3, 9)).reshape(n, 3, 3, 3)
    return PostureDerivatives(
        posture=posture,
        value=q.reshape(shape + (3,)),
        jacobian=jac.reshape(shape + (3, 3)),
        hessian=hess.reshape(shape + (3, 3, 3)),
    )
