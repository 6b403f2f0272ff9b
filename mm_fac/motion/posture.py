r"""The base's 6D pose on a terrain: z, roll and pitch from (x, y, heading) (paper section 2).

Two methods:

- ``closed-form``: the paper's linearised solution (eq. 7-15, errata fixed as listed in
  mm_fac.conventions): the rotation is linearised in roll and pitch and the terrain in a
  plane through ``g(x, y)`` at the chassis centre; the ``n`` contact equations (eq. 8) are
  solved in the least-squares sense, each wheel at its contact on level ground
  (``h - r z``, :attr:`~mm_fac.robot.wheels.Wheels.rest_contacts`). With four equal legs this
  is eq. 15.
- ``exact``: eq. 3 with the full rotation ``R = Rz(heading) Ry(pitch) Rx(roll)``. A rigid
  chassis on a curved surface cannot touch with all its ``n >= 3`` wheels, so
  ``(z, roll, pitch)`` minimise the sum of squared wheel gaps ``gap_i = c_iz - g(c_ix, c_iy)``
  (vertical gaps). Solved by Newton's method on the gradient of that sum.

**Contacts** (:class:`~mm_fac.robot.wheels.Wheels`). For a point contact (the paper's model)
``c_i = p + R h_i`` with the offset ``h_i`` in B, as in eq. 3. A wheel of radius ``r > 0``
touches with its rim: with the hub ``h_W = p + R h`` and the axis ``a_W = R a`` in W,

.. math::

    c = h_W - r\,d(n(c)), \qquad
    d = \frac{n - (n \cdot a_W)\, a_W}{|n - (n \cdot a_W)\, a_W|}\ \text{(disk)}, \qquad
    d = n\ \text{(sphere)},

``n(c)`` the terrain's upward unit normal at the contact itself, so the contact moves around
the rim as the ground tilts under the wheel. That is the rim (sphere) point where the rim's
tangent is perpendicular to ``n``: the point of least vertical gap ``c_z - g(c_x, c_y)``
over the rim. Eq. 3 so changes in one place: each wheel's ``gap_i`` is the vertical gap of
that point, a function of ``(q, p)`` through ``R``, ``h_W`` and the terrain's slope; the
objective and the Newton solve are unchanged, and with ``r = 0`` it is the point contact.
The contact is found by the fixed-point iteration ``c <- h_W - r d(n(c))`` from the hub's
ground point (:func:`contact_points`, until the step is below 1e-12 m); it contracts at a
rate ``~ r |g''|`` (a wheel smaller than the ground's radius of curvature).

**Derivatives.** The first and second derivatives of the exact solution with respect to
``(x, y, heading)`` (needed for accelerations) follow from the implicit function theorem
applied to the optimality condition ``F(q, p) = d/dq (1/2 sum gap_i^2) = 0`` with
``q = (z, roll, pitch)``, ``p = (x, y, heading)``:

.. math::

    F_q Q + F_p = 0, \qquad
    F_q Q_{ab} + W_a^T \nabla^2 F\, W_b = 0, \quad W = [Q; I].

CasADi differentiates the residual symbolically; the terrain enters through its jet (height
and derivatives to order 3) at the contact points, as a local cubic Taylor polynomial that is
exact to the order needed at the evaluation point. For a rim the contact is computed inside
the expression by the same fixed-point iteration unrolled :data:`RIM_ITERATIONS` times from
the hub's ground point, the normal taken from that Taylor polynomial, so CasADi differentiates
the converged map. ``F_ww`` needs the gaps' derivatives to order 3; a rim's gap is stationary
in the rim angle (the contact is its minimum), so these need the terrain's derivatives to
order 3 only, which the jet gives exactly at the contact. ``F``, ``F_w``, ``F_ww``, hence the
jacobian and hessian of ``q``, are exact up to the Newton tolerance and, for rims, the
unrolled iteration's error, which shrinks by ``~ r |g''|`` per step: with 0.3 m wheels on the
test terrains (``r |g''|`` up to 0.05) the contact is within 1.2e-12 m of the converged one
and its jacobian in ``(q, p)`` within 4e-12 (``python -m planners.tools.rim_survey``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Final

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from mm_fac.errors import InputError, PostureError
from mm_fac.robot.wheels import MIN_WHEELS, Wheels
from mm_fac.world.terrain import Terrain

METHODS = ("exact", "closed-form")
RIM_ITERATIONS: Final = 8
"""Fixed-point steps of a rim contact unrolled in the CasADi residual (module docstring)."""
_QUADRATIC_STOP = 1e-6  # Newton converges quadratically: after such a step the error is ~1e-12
_MAX_ITER = 40
_RIM_STOP = 1e-12  # [m] step of the numeric rim fixed point at which it has converged
_RIM_MAX_ITER = 100

Height = Callable[[ca.SX, ca.SX], ca.SX]
"""``g(x, y)`` of CasADi expressions [m]."""
Slope = Callable[[ca.SX, ca.SX], tuple[ca.SX, ca.SX]]
"""``(g_x, g_y)(x, y)`` of CasADi expressions."""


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
        Wheel contact points in W [m], shape ``S + (n, 3)``, in the wheels' order.
    gaps : np.ndarray
        Height of each contact point above the terrain [m], shape ``S + (n,)``.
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


def _as_wheels(wheel_offsets: Wheels | ArrayLike) -> Wheels:
    """A :class:`Wheels` as it is, an (n, 3) array of point offsets in B as `Wheels.points`."""
    if isinstance(wheel_offsets, Wheels):
        return wheel_offsets
    offsets = np.asarray(wheel_offsets, dtype=float)
    if offsets.ndim != 2 or offsets.shape[1] != 3 or offsets.shape[0] < MIN_WHEELS:
        raise InputError(f"wheel_offsets must have shape (n, 3) with n >= {MIN_WHEELS}, got "
                         f"{offsets.shape}")
    return Wheels.points(offsets)


def contact_points(
    x: ArrayLike, y: ArrayLike, z: ArrayLike, *, heading: ArrayLike, roll: ArrayLike,
    pitch: ArrayLike, wheel_offsets: Wheels | np.ndarray, terrain: Terrain | None = None,
) -> np.ndarray:
    """Wheel contact points in W; shape ``S + (n, 3)`` [m].

    ``c_i = p + R h_i`` for point contacts (eq. 3); for rims the fixed point
    ``c = h_W - r d(n(c))`` on ``terrain`` (module docstring), which they need.

    Raises
    ------
    InputError
        Rim contacts without a terrain.
    PostureError
        If a rim's fixed-point iteration does not converge (a wheel larger than the ground's
        radius of curvature).
    """
    wheels = _as_wheels(wheel_offsets)
    rot = rotation_matrix(heading=heading, roll=roll, pitch=pitch)
    centre = np.stack(np.broadcast_arrays(*(np.asarray(a, float) for a in (x, y, z))), axis=-1)
    hubs = centre[..., None, :] + np.einsum("...jk,ik->...ij", rot, wheels.hubs)
    if wheels.are_points:
        return hubs
    if terrain is None:
        raise InputError("rim contacts (wheels of radius > 0) lie where the ground's normal "
                         "points: pass the terrain")
    return _rim_contacts(terrain, wheels, centre, rot, hubs)


def _rim_contacts(terrain: Terrain, wheels: Wheels, centre: np.ndarray, rot: np.ndarray,
                  hubs: np.ndarray) -> np.ndarray:
    """Fixed point ``c = h_W - r d(n(c))``, S + (n, 3), from below the hubs ``h_W`` (``hubs``)."""
    contacts = hubs
    for _ in range(_RIM_MAX_ITER):
        normals = terrain.normal(contacts[..., 0], contacts[..., 1])
        normals_body = np.einsum("...ji,...nj->...ni", rot, normals)  # R^T n
        new = centre[..., None, :] + np.einsum("...jk,...ik->...ij", rot,
                                               wheels.contact_points(normals_body))
        step = float(np.max(np.abs(new[..., :2] - contacts[..., :2]), initial=0.0))
        contacts = new
        if step < _RIM_STOP:
            return contacts
    raise PostureError(f"the rim contacts did not converge (last step {step:.3g} m): is a "
                       f"wheel (radii {wheels.radii.tolist()} m) larger than the ground's "
                       "radius of curvature?")


def _validate(
    x: ArrayLike, y: ArrayLike, heading: ArrayLike, wheel_offsets: Wheels | ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, Wheels]:
    arrays = []
    for name, value in (("x", x), ("y", y), ("heading", heading)):
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite, got {value!r}")
        arrays.append(arr)
    wheels = _as_wheels(wheel_offsets)
    xb, yb, hb = np.broadcast_arrays(*arrays)
    return xb, yb, hb, wheels


def closed_form(
    terrain: Terrain, wheel_offsets: Wheels | ArrayLike, x: ArrayLike, y: ArrayLike,
    heading: ArrayLike,
) -> Posture:
    r"""Linearised posture, eq. 7-15 (errata fixed), as a least-squares solve of eq. 8.

    With the rotation linearised, ``R o ~ Rz(heading) (o + (roll, pitch, 0) x o)``, and the
    terrain linearised at the chassis centre (eq. 7 with ``k3 = g(x, y)``), each wheel gives

    .. math::

        z + \mathrm{roll}\,(o_y + k_l o_z) - \mathrm{pitch}\,(o_x + k_f o_z)
        = g - o_z + k_f o_x + k_l o_y,

    with ``k_f = g_x cos(heading) + g_y sin(heading)`` the slope along the heading and
    ``k_l = -g_x sin(heading) + g_y cos(heading)`` the slope to the left; ``o`` is the
    wheel's contact on level ground, ``h - r z`` (the point itself for a point contact).
    The contacts and gaps of the result are the true ones (rims included).
    """
    xb, yb, hb, wheels = _validate(x, y, heading, wheel_offsets)
    z, roll, pitch = _closed_form_solution(terrain, wheels.rest_contacts, xb, yb, hb)
    return _posture(terrain, wheels, xb, yb, hb, z, roll, pitch, "closed-form")


def _closed_form_solution(terrain: Terrain, offsets: np.ndarray, xb: np.ndarray, yb: np.ndarray,
                          hb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(z, roll, pitch)`` of eq. 8 by least squares (see :func:`closed_form`)."""
    jet = terrain.jet(xb, yb)
    g, gx, gy = jet[..., 0], jet[..., 1], jet[..., 2]
    ch, sh = np.cos(hb), np.sin(hb)
    k_f = gx * ch + gy * sh
    k_l = -gx * sh + gy * ch
    ox, oy, oz = offsets[:, 0], offsets[:, 1], offsets[:, 2]
    matrix = np.empty(xb.shape + (offsets.shape[0], 3))
    matrix[..., 0] = 1.0
    matrix[..., 1] = oy + k_l[..., None] * oz
    matrix[..., 2] = -(ox + k_f[..., None] * oz)
    rhs = g[..., None] - oz + k_f[..., None] * ox + k_l[..., None] * oy
    solution = (np.linalg.pinv(matrix) @ rhs[..., None])[..., 0]
    z, roll, pitch = solution[..., 0], solution[..., 1], solution[..., 2]
    return z, roll, pitch


def _posture(
    terrain: Terrain, wheels: Wheels, x: np.ndarray, y: np.ndarray, heading: np.ndarray,
    z: np.ndarray, roll: np.ndarray, pitch: np.ndarray, method: str,
) -> Posture:
    contacts = contact_points(x, y, z, heading=heading, roll=roll, pitch=pitch,
                              wheel_offsets=wheels, terrain=terrain)
    gaps = contacts[..., 2] - terrain.height(contacts[..., 0], contacts[..., 1])
    return Posture(x, y, heading, z, roll, pitch, contacts, gaps, method)


def contact_expressions(
    centre: ca.SX, rot: ca.SX, hubs: ca.SX | ca.DM, radii: ca.SX | ca.DM, axes: ca.SX | ca.DM,
    shapes: tuple[str, ...], height: Callable[[int], Height], slope: Callable[[int], Slope],
    iterations: int = RIM_ITERATIONS,
) -> tuple[ca.SX, ca.SX]:
    """Contact points (n x 3) in W and vertical gaps (n) as CasADi expressions (eq. 3).

    Parameters
    ----------
    centre, rot : casadi.SX
        Chassis CoM ``p`` (3) in W [m] and rotation ``R`` (3 x 3, B -> W).
    hubs, radii, axes : casadi.SX or casadi.DM
        (n, 3) hubs in B [m], (n) radii [m], (n, 3) unit axes in B, as in :class:`Wheels`.
    shapes : tuple of str
        The wheels' shapes: the point contact ``p + R h`` or the rim's fixed point
        ``c = h_W - r d(n(c))`` unrolled ``iterations`` times from the hub's ground point.
    height, slope : callable
        ``height(i)`` and ``slope(i)``: the terrain ``g`` and ``(g_x, g_y)`` under wheel ``i``.
    iterations : int
        Fixed-point steps of a rim contact, :data:`RIM_ITERATIONS` by default.
    """
    points, gaps = [], []
    for i, shape in enumerate(shapes):
        c = centre + rot @ hubs[i, :].T
        if shape != "point":
            c = _rim_contact(c, rot @ axes[i, :].T, radii[i], shape == "sphere", slope(i),
                             iterations)
        points.append(c.T)
        gaps.append(c[2] - height(i)(c[0], c[1]))
    return ca.vertcat(*points), ca.vertcat(*gaps)


def _rim_contact(hub: ca.SX, axis: ca.SX, radius: ca.SX, sphere: bool, slope: Slope,
                 iterations: int) -> ca.SX:
    """``c = hub - r d(n(c))`` unrolled ``iterations`` times from ``hub``'s ground point."""
    c = hub
    for _ in range(iterations):
        g_x, g_y = slope(c[0], c[1])
        direction = ca.vertcat(-g_x, -g_y, 1.0)  # the upward normal, not yet unit
        if not sphere:
            direction = direction - ca.dot(direction, axis) * axis
        c = hub - radius * direction / ca.norm_2(direction)
    return c


def taylor_height(jet: ca.SX, anchor: ca.SX, x: ca.SX, y: ca.SX) -> ca.SX:
    """The cubic Taylor polynomial of the terrain about ``anchor`` with ``jet`` (JET_ORDER)."""
    dx, dy = x - anchor[0], y - anchor[1]
    j = [jet[k] for k in range(10)]
    return (j[0] + j[1] * dx + j[2] * dy
            + 0.5 * (j[3] * dx**2 + 2 * j[4] * dx * dy + j[5] * dy**2)
            + (j[6] * dx**3 + 3 * j[7] * dx**2 * dy + 3 * j[8] * dx * dy**2
               + j[9] * dy**3) / 6.0)


def taylor_slope(jet: ca.SX, anchor: ca.SX, x: ca.SX, y: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(g_x, g_y)`` of :func:`taylor_height`."""
    dx, dy = x - anchor[0], y - anchor[1]
    j = [jet[k] for k in range(10)]
    return (j[1] + j[3] * dx + j[4] * dy + 0.5 * (j[6] * dx**2 + 2 * j[7] * dx * dy
                                                   + j[8] * dy**2),
            j[2] + j[4] * dx + j[5] * dy + 0.5 * (j[7] * dx**2 + 2 * j[8] * dx * dy
                                                   + j[9] * dy**2))


def _packed_slices(shapes: tuple[str, ...]) -> dict[str, slice]:
    """Where each input sits in the packed vector of one pose, each block column-major.

    ``q`` (3), ``p`` (3), hubs (n x 3), jets (n x 10), anchors (n x 2), and with rims their
    radii (n) and axes (n x 3).
    """
    n = len(shapes)
    sizes = {"q": 3, "p": 3, "hubs": 3 * n, "jets": 10 * n, "anchors": 2 * n}
    if any(shape != "point" for shape in shapes):
        sizes |= {"radii": n, "axes": 3 * n}
    slices, start = {}, 0
    for name, size in sizes.items():
        slices[name] = slice(start, start + size)
        start += size
    return slices


@lru_cache(maxsize=16)
def _residual_expressions(shapes: tuple[str, ...]) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """The packed input of one pose, its gaps (n), ``F`` (3) and ``w = (q, p)`` (6).

    One per wheel layout ``shapes`` (the point contact needs neither radius nor axis).
    """
    n = len(shapes)
    where = _packed_slices(shapes)
    packed = ca.SX.sym("packed", max(s.stop for s in where.values()))
    q, p = packed[where["q"]], packed[where["p"]]
    hubs = ca.reshape(packed[where["hubs"]], n, 3)
    jets = ca.reshape(packed[where["jets"]], n, 10)
    anchors = ca.reshape(packed[where["anchors"]], n, 2)
    radii = packed[where["radii"]] if "radii" in where else ca.SX.zeros(n)
    axes = ca.reshape(packed[where["axes"]], n, 3) if "axes" in where else ca.SX.zeros(n, 3)
    z, roll, pitch = q[0], q[1], q[2]
    x, y, heading = p[0], p[1], p[2]
    ch, sh, cp, sp = ca.cos(heading), ca.sin(heading), ca.cos(pitch), ca.sin(pitch)
    cr, sr = ca.cos(roll), ca.sin(roll)
    rot = ca.vertcat(
        ca.horzcat(ch * cp, ch * sp * sr - sh * cr, ch * sp * cr + sh * sr),
        ca.horzcat(sh * cp, sh * sp * sr + ch * cr, sh * sp * cr - ch * sr),
        ca.horzcat(-sp, cp * sr, cp * cr),
    )

    def height(i: int) -> Height:
        return partial(taylor_height, jets[i, :], anchors[i, :])

    def slope(i: int) -> Slope:
        return partial(taylor_slope, jets[i, :], anchors[i, :])

    gap = contact_expressions(ca.vertcat(x, y, z), rot, hubs, radii, axes, shapes, height,
                              slope)[1]
    optimality = ca.gradient(0.5 * ca.dot(gap, gap), q)
    return packed, gap, optimality, ca.vertcat(q, p)


@lru_cache(maxsize=32)
def _residual_function(shapes: tuple[str, ...], which: int) -> ca.Function:
    """CasADi function of one packed pose: ``which = 0`` (gaps, F, F_q), ``1`` (F_w, F_ww).

    Built once per wheel layout ``shapes``, each when first needed (for rims ``F_ww`` takes
    seconds). One packed input vector keeps CasADi's per-call overhead small (the planner
    calls these for every candidate state).
    """
    packed, gap, optimality, w = _residual_expressions(shapes)
    f_w = ca.jacobian(optimality, w)
    if which == 0:
        return ca.Function("posture_newton", [packed],
                           [ca.vertcat(gap, optimality, ca.vec(f_w[:, :3]))])
    f_ww = ca.vertcat(*[ca.vec(ca.hessian(optimality[k], w)[0]).T for k in range(3)])
    # common subexpressions merged: a third fewer operations, the same values
    return ca.Function("posture_derivs", [packed], [ca.vertcat(ca.vec(f_w), ca.vec(f_ww))],
                       {"cse": True})


@lru_cache(maxsize=64)
def _mapped(shapes: tuple[str, ...], which: int, batch: int) -> ca.Function:
    fun = _residual_function(shapes, which)
    return fun if batch == 1 else fun.map(batch)


def _evaluate(which: int, terrain: Terrain, wheels: Wheels, q: np.ndarray,
              p: np.ndarray) -> np.ndarray:
    """Evaluate a residual function for poses ``q, p`` of shape (m, 3); output (k, m).

    The terrain jet is taken at the current contact points (which raises off a map).
    """
    m, n = q.shape[0], wheels.n
    contacts = contact_points(p[:, 0], p[:, 1], q[:, 0], heading=p[:, 2], roll=q[:, 1],
                              pitch=q[:, 2], wheel_offsets=wheels, terrain=terrain)
    jets = terrain.jet(contacts[..., 0], contacts[..., 1])  # (m, n, 10)
    where = _packed_slices(wheels.shapes)
    packed = np.empty((max(s.stop for s in where.values()), m))
    packed[where["q"]] = q.T
    packed[where["p"]] = p.T
    packed[where["hubs"]] = wheels.hubs.ravel(order="F")[:, None]
    packed[where["jets"]] = jets.transpose(2, 1, 0).reshape(10 * n, m)
    packed[where["anchors"]] = contacts[..., :2].transpose(2, 1, 0).reshape(2 * n, m)
    if "radii" in where:
        packed[where["radii"]] = wheels.radii[:, None]
        packed[where["axes"]] = wheels.axes.ravel(order="F")[:, None]
    return np.asarray(_mapped(wheels.shapes, which, m)(packed)).reshape(-1, m)


def _solve_exact(terrain: Terrain, wheels: Wheels, p: np.ndarray,
                 q0: np.ndarray) -> np.ndarray:
    q = q0.copy()
    m, n = q.shape[0], wheels.n
    for _ in range(_MAX_ITER):
        out = _evaluate(0, terrain, wheels, q, p)
        f = out[n:n + 3].T  # (m, 3)
        jac = out[n + 3:n + 12].T.reshape(m, 3, 3).transpose(0, 2, 1)  # column-major vec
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
    terrain: Terrain, wheel_offsets: Wheels | ArrayLike, x: ArrayLike, y: ArrayLike,
    heading: ArrayLike,
) -> Posture:
    """Exact posture: least-squares solution of eq. 3 with the full rotation.

    Parameters
    ----------
    terrain : Terrain
        The ground ``z = g(x, y)``.
    wheel_offsets : Wheels or array (n, 3)
        The wheels (point contacts or rims, module docstring), or the ``n >= 3`` point
        contacts in B from the chassis CoM [m], in the robot's wheel order.
    x, y, heading : array_like
        Chassis CoM horizontal position [m] and heading [rad]; broadcast together.

    Raises
    ------
    PostureError
        If Newton's method (or a rim's contact) does not converge.
    OutOfMapError
        If a wheel leaves an elevation map.
    """
    xb, yb, hb, wheels = _validate(x, y, heading, wheel_offsets)
    z0, roll0, pitch0 = _closed_form_solution(terrain, wheels.rest_contacts, xb, yb, hb)
    p = np.stack([xb.ravel(), yb.ravel(), hb.ravel()], axis=-1)
    q0 = np.stack([np.ravel(z0), np.ravel(roll0), np.ravel(pitch0)], axis=-1)
    q = _solve_exact(terrain, wheels, p, q0) if p.shape[0] else q0
    shape = xb.shape
    z, roll, pitch = (q[:, k].reshape(shape) for k in range(3))
    return _posture(terrain, wheels, xb, yb, hb, z, roll, pitch, "exact")


def solve(
    terrain: Terrain, wheel_offsets: Wheels | ArrayLike, x: ArrayLike, y: ArrayLike,
    heading: ArrayLike, method: str = "exact",
) -> Posture:
    """Posture by ``method`` (``"exact"`` or ``"closed-form"``); see :func:`exact`."""
    if method == "exact":
        return exact(terrain, wheel_offsets, x, y, heading)
    if method == "closed-form":
        return closed_form(terrain, wheel_offsets, x, y, heading)
    raise InputError(f"method must be one of {METHODS}, got {method!r}")


def derivatives(
    terrain: Terrain, wheel_offsets: Wheels | ArrayLike, x: ArrayLike, y: ArrayLike,
    heading: ArrayLike,
) -> PostureDerivatives:
    """Exact ``(z, roll, pitch)`` and its first and second derivatives w.r.t. ``(x, y, heading)``.

    Implicit function theorem on the optimality condition of the exact solve (module
    docstring); exact up to the solver tolerance (and, for rims, the unrolled fixed point's
    error), including on curved terrain where the wheel gaps are not zero.
    """
    wheels = _as_wheels(wheel_offsets)
    posture = exact(terrain, wheels, x, y, heading)
    shape = posture.z.shape
    p = np.stack([posture.x.ravel(), posture.y.ravel(), posture.heading.ravel()], axis=-1)
    q = np.stack([posture.z.ravel(), posture.roll.ravel(), posture.pitch.ravel()], axis=-1)
    m = q.shape[0]
    out = _evaluate(1, terrain, wheels, q, p)
    f_w = out[:18].T.reshape(m, 6, 3).transpose(0, 2, 1)  # (m, 3, 6)
    f_ww = out[18:].T.reshape(m, 36, 3).transpose(0, 2, 1).reshape(m, 3, 6, 6)  # symmetric
    f_q, f_p = f_w[..., :3], f_w[..., 3:]
    jac = -np.linalg.solve(f_q, f_p)  # (m, 3, 3)
    w = np.concatenate([jac, np.broadcast_to(np.eye(3), jac.shape)], axis=1)  # (m, 6, 3)
    curvature = np.einsum("nia,nkij,njb->nkab", w, f_ww, w)  # (m, 3, 3, 3)
    hess = -np.linalg.solve(f_q, curvature.reshape(m, 3, 9)).reshape(m, 3, 3, 3)
    return PostureDerivatives(
        posture=posture,
        value=q.reshape(shape + (3,)),
        jacobian=jac.reshape(shape + (3, 3)),
        hessian=hess.reshape(shape + (3, 3, 3)),
    )
