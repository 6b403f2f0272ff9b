r"""Wheel contact forces and the stability constraints (paper eq. 17-18, 28-33).

At the ``n >= 3`` contact points (``robot.wheels``, in the wheel order of mm_fac.conventions),
the upward terrain normals ``n_i`` (eq. 17, sign fixed: see mm_fac.conventions) and the
traction directions ``t_i = mu_i x n_i / |mu_i x n_i|`` (eq. 18, ``mu_i`` the wheel axis,
body y) span the forces the wheels can apply. ``A C = D`` (eq. 28) with

- ``paper`` model: ``C = [T_1..T_n, N_1..N_n]``, ``A`` 6 x 2n;
- ``lateral`` model (the default): ``C = [T_1..T_n, N_1..N_n, L_1..L_n]``, ``A`` 6 x 3n,
  ``L_i`` along ``l_i = n_i x t_i``, the wheel axis projected onto the contact plane (the
  side force the paper's model cannot produce; see
  mm_fac.conventions);
- ``compliant`` model: the lateral ``A`` and ``C``, the forces of a rigid chassis on one spring
  per contact (:attr:`mm_fac.robot.wheels.Wheels.stiffness`, ``K_i = diag(k_t, k_n, k_l)``
  [N/m]): a small chassis displacement ``delta`` (6,) stretches them by ``A^T delta``, so
  ``C = K A^T delta`` and ``A C = D`` give ``C = K A^T (A K A^T)^{-1} D``, the distribution
  that minimises ``C^T K^{-1} C``, computed as ``C = S (A S)^+ D`` with ``S = K^{1/2}`` (columns
  of ``A`` scaled, the same truncated or smooth pseudo-inverse; ``K = c I`` gives the lateral
  model's ``A^+ D``); plus, where the ground twists under the contacts (the posture's gaps),
  the springs' preload the chassis cannot relieve (:func:`_twist_forces`). Stable when those
  normals are ``>= 0`` and some ``T``, ``L`` within the pyramids of *those* normals apply the
  rest of ``D`` (:func:`compliant_rows`): the springs set the normals, the drive and friction
  the tangential forces, a wheel slipping until the others take its load. Chosen as the
  default by the simulator (``planners.tools.sim_survey``);
- ``cwc`` model: the lateral ``A`` and ``C``, but stable when *some* ``C`` within the friction
  pyramids gives ``A C = D`` (the contact wrench cone, :mod:`mm_fac.physics.wrench_cone`).

What a contact carries (:attr:`mm_fac.robot.wheels.Wheels.carries`: a ``"wheel"`` ``T`` and
``L``, an ``"omni"`` wheel ``T`` only, a ``"caster"`` neither) keeps the layout of ``C``: every
contact has its ``T``, ``N`` (and ``L``) entry, and a direction a contact does not carry is a
zero column of ``A``. The minimum-norm solution gives such an entry 0, and it is computed so
(:func:`solve_contact_batch` inverts the carried columns only and leaves the others exactly 0;
the pseudo-inverse of the whole ``A`` would give them rounding noise of 1e-17 N). The layout
stays the same for every robot with ``n`` contacts (``C[:n]`` is ``T``, ``C[n:2n]`` is ``N``),
and the friction rows name only what is carried: a caster has its ``N_i >= 0`` row alone, an omni
wheel ``+-T_i <= rho N_i``, a wheel its pyramid (no row reads ``0 <= 0``).

The forces of ``paper`` and ``lateral`` are the truncated pseudo-inverse solution ``C = A^+ D``
(singular values below ``rcond * sigma_max`` dropped; ``compliant``: ``S (A S)^+ D`` and its
preload). As ``D(u) = D0 + J u`` is affine in the control, so is ``C(u) = c0 + K u``, and the
stability constraints (eq. 31-33; the friction pyramid ``|T_i| + |L_i| <= rho N_i`` for the
lateral model; :func:`compliant_rows` ``S C <= 0`` for the compliant one) are linear:
``G u <= h``. For ``cwc`` the rows are the cone's facets on the wrench, ``F D(u) <= 0``:
linear too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from mm_fac.conventions import (
    CONTACT_MODELS,
    DEFAULT_CONTACT_MODEL,
    DEFAULT_RCOND,
    DEFAULT_RHO,
    INVERSES,
)
from mm_fac.errors import InputError
from mm_fac.fac.constraints import Constraints
from mm_fac.physics.dynamics import Wrench
from mm_fac.physics.layout import Carries, CarryKey, carried_columns, carry_key, contact_count
from mm_fac.physics.wrench_cone import cone_facets, friction_facets
from mm_fac.robot.wheels import Wheels
from mm_fac.vectors import cross_rows


@dataclass(frozen=True)
class ContactModel:
    """How the wheel forces are modelled and judged: one value, passed everywhere.

    Attributes
    ----------
    name : str
        ``"lateral"`` (default): traction ``T_i``, normal ``N_i`` and a side force ``L_i``
        along each wheel axis projected onto its contact plane (``A`` 6 x 3n), the
        minimum-norm ``C = A^+ D``, stable when ``N_i >= 0`` and
        ``|T_i| + |L_i| <= rho N_i`` (the friction pyramid); continuous on smooth terrain.
        ``"paper"``: eq. 28 as published, ``T_i`` and ``N_i`` only (``A`` 6 x 2n), stable when
        ``N_i >= 0`` and ``|T_i| <= rho N_i`` (eq. 31-33). ``"compliant"``: the lateral ``A``
        and ``C``, the forces of a rigid chassis on a spring per contact of stiffness
        ``K_i = diag(k_t, k_n, k_l)`` [N/m] (:attr:`~mm_fac.robot.wheels.Wheels.stiffness`, from
        the robot description's ``[wheels]`` keys ``traction_stiffness``, ``normal_stiffness``,
        ``lateral_stiffness``; defaults ``k_n = m g / (n * 0.01 m)``, ``k_l = 0.5 k_n``,
        ``k_t = k_n`` where traction is carried): ``C = K A^T (A K A^T)^{-1} D``, the
        stiffness-weighted minimum-norm distribution (minimises ``C^T K^{-1} C``), computed as
        ``S (A S)^+ D``, ``S = K^{1/2}``, with this model's ``rcond`` and ``inverse``, plus the
        springs' preload where the ground twists under the contacts; stable when its normals
        are ``>= 0`` and friction within those normals' pyramids can apply the rest of ``D``
        (:func:`compliant_rows`). ``"cwc"``: stable when some ``C``
        within the friction pyramids applies ``D`` (the contact wrench cone,
        :mod:`mm_fac.physics.wrench_cone`); its forces are the least-norm such ``C``.
    rho : float
        Friction coefficient (dimensionless, >= 0).
    rcond : float
        Cut-off of the truncated pseudo-inverse ``C = A^+ D``: singular values below
        ``rcond * sigma_max`` are dropped (in [0, 1)); the cut-off of the smooth one too.
    inverse : str
        ``"truncated"`` (the paper's, eq. 29-30): ``A^+`` keeps the singular values above
        ``c = rcond sigma_max``, so where the smallest one crosses the cut-off the forces jump
        (rank 5 <-> 6), and just above it ``1 / sigma_min`` is large. ``"smooth"``: each
        singular value ``s`` is inverted as ``w(s / c) / s``, ``w`` rising as a smoothstep
        from 0 at ``s = c`` to 1 at ``s = 2 c``: the same inverse as the truncated one
        wherever no singular value lies within ``[c, 2 c]``, and continuous in ``A`` (no
        jump at the cut-off). A damped least-squares inverse (``s / (s^2 + c^2)``) is
        continuous too but inverts ``s = c`` as ``1 / (2 c)``, the largest gain there is:
        on the paper-type sinusoids it made FAC 0 where the truncated inverse has 2500.
    """

    name: str = DEFAULT_CONTACT_MODEL
    rho: float = DEFAULT_RHO
    rcond: float = DEFAULT_RCOND
    inverse: str = "truncated"

    def __post_init__(self) -> None:
        _check_model(self.name)
        rho, rcond = _number("rho", self.rho), _number("rcond", self.rcond)
        if not (np.isfinite(rho) and rho >= 0):
            raise InputError(f"rho must be a finite number >= 0, got {self.rho!r}")
        if not (np.isfinite(rcond) and 0 <= rcond < 1):
            raise InputError(f"rcond must be in [0, 1), got {self.rcond!r}")
        if self.inverse not in INVERSES:
            raise InputError(f"inverse must be one of {INVERSES}, got {self.inverse!r}")
        if self.inverse == "smooth" and rcond == 0:
            raise InputError("the smooth inverse needs rcond > 0 (its cut-off)")
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "rcond", rcond)

    def n_forces(self, n: int) -> int:
        """Length of ``C`` for ``n`` contacts: ``2 n`` (paper) or ``3 n`` (the others)."""
        return (2 if self.name == "paper" else 3) * n

    def force_rows(self, wheels: Wheels) -> np.ndarray:
        """Rows ``S`` of the stability constraints ``S C <= 0`` (see :func:`constraint_rows`)."""
        return constraint_rows(self.name, self.rho, wheels.n, wheels.carries)

    def row_names(self, wheels: Wheels, normal_floor: str = "0") -> tuple[str, ...]:
        """Names of the rows of :meth:`force_rows`, e.g. ``"front_left: +T <= rho N"``.

        ``normal_floor`` names the bound of the normal-force rows (``"N >= 0"``; the time
        scaling's rows hold ``N >= N_min``).
        """
        return constraint_names(self.name, wheels.names, normal_floor, wheels.carries)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (``ContactModel(**d)`` rebuilds it)."""
        return {"name": self.name, "rho": self.rho, "rcond": self.rcond,
                "inverse": self.inverse}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ContactModel:
        """Inverse of :meth:`as_dict`: every key it writes, nothing else (else InputError)."""
        keys = {"name", "rho", "rcond", "inverse"}
        if not isinstance(data, dict) or set(data) != keys:
            got = sorted(data) if isinstance(data, dict) else type(data).__name__
            raise InputError(f"a contact model needs exactly the keys {sorted(keys)}, got {got}")
        return cls(str(data["name"]), _number("rho", data["rho"]),
                   _number("rcond", data["rcond"]), str(data["inverse"]))


def _number(name: str, value: object) -> float:
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None


def as_contact_model(contact: ContactModel | str | None) -> ContactModel:
    """``contact`` as a :class:`ContactModel`: a model name gets the default friction."""
    if contact is None:
        return _DEFAULT_MODEL
    if isinstance(contact, ContactModel):
        return contact
    if isinstance(contact, str):
        return ContactModel(contact)
    raise InputError(f"contact must be a ContactModel or a model name {CONTACT_MODELS}, got "
                     f"{contact!r}")


@dataclass(frozen=True)
class ContactFrames:
    """Contact geometry at one pose, all in W.

    Attributes
    ----------
    points : np.ndarray
        (n, 3) contact points [m].
    levers : np.ndarray
        (n, 3) ``r_i`` from the chassis CoM to each contact point [m] (eq. 21).
    normals, tractions, axles : np.ndarray
        (n, 3) unit vectors ``n_i`` (eq. 17), ``t_i`` (eq. 18), ``mu_i`` (body y).
    laterals : np.ndarray
        (n, 3) unit side directions ``l_i = n_i x t_i``: ``mu_i`` projected onto the contact
        plane (tangent to the ground, unlike ``mu_i`` where the ground curves under a wheel).
    """

    points: np.ndarray
    levers: np.ndarray
    normals: np.ndarray
    tractions: np.ndarray
    axles: np.ndarray
    laterals: np.ndarray


def contact_frames(terrain_normals: np.ndarray, points: np.ndarray, com: np.ndarray,
                   rotation: np.ndarray) -> ContactFrames:
    """Normals, traction and axle directions at the contacts (eq. 17-18).

    Parameters
    ----------
    terrain_normals : np.ndarray
        (n, 3) upward unit terrain normals at the contact points.
    points : np.ndarray
        (n, 3) contact points in W [m].
    com : np.ndarray
        (3,) chassis CoM in W [m].
    rotation : np.ndarray
        (3, 3) chassis rotation B -> W.
    """
    axle = rotation[:, 1]
    cross = cross_rows(axle[None, :], terrain_normals)
    tractions = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    return ContactFrames(points=points, levers=points - com, normals=terrain_normals,
                         tractions=tractions, axles=np.tile(axle, (len(points), 1)),
                         laterals=cross_rows(terrain_normals, tractions))


def contact_matrix(frames: ContactFrames, model: str = DEFAULT_CONTACT_MODEL,
                   carries: Carries = None) -> np.ndarray:
    """``A`` of eq. 28: columns ``[f; r x f]`` for each unit force direction, in ``C`` order.

    ``carries`` (n, 2) bool (:attr:`Wheels.carries`: ``T``, ``L`` per contact; default every
    contact carries both): a direction a contact does not carry is a zero column.
    """
    _check_model(model)
    directions = [frames.tractions, frames.normals]
    if model != "paper":
        directions.append(frames.laterals)
    forces = np.concatenate(directions)  # (n_C, 3) in C order
    levers = np.tile(frames.levers, (len(directions), 1))
    matrix = np.concatenate([forces, cross_rows(levers, forces)], axis=1).T
    return _zero_uncarried(matrix, model, len(frames.points), carries)


def _zero_uncarried(matrices: np.ndarray, model: str, n: int, carries: Carries
                    ) -> np.ndarray:
    """``matrices`` (..., 6, n_C) with the columns of what no contact carries zeroed."""
    if carries is None:
        return matrices
    return np.where(carried_columns(carry_key(n, carries), model != "paper"), matrices, 0.0)


def _check_model(model: str) -> None:
    if model not in CONTACT_MODELS:
        raise InputError(f"contact model must be one of {CONTACT_MODELS}, got {model!r}")


def truncated_pinv(matrix: np.ndarray, rcond: float) -> tuple[np.ndarray, int, np.ndarray]:
    """Pseudo-inverse dropping singular values below ``rcond * sigma_max``; also rank, sigmas."""
    inverses, ranks, sigmas = truncated_pinv_batch(np.asarray(matrix)[None], rcond)
    return inverses[0], int(ranks[0]), sigmas[0]


def constraint_rows(model: str, rho: float, n: int, carries: Carries = None) -> np.ndarray:
    """Rows ``S`` with the stability constraints ``S C <= 0`` (eq. 31-33), shape (m, n_C).

    Per contact ``i`` (``n`` of them, ``carries`` (n, 2) bool what each carries, ``T`` and
    ``L``; default every contact both): ``-N_i <= 0``, then its friction rows
    ``+-T_i - rho N_i <= 0`` (paper; the others for a contact without ``L``, an omni
    wheel) or the friction pyramid ``+-T_i +- L_i - rho N_i <= 0`` (lateral, compliant, cwc).
    A caster has its ``N_i`` row alone: no row holds a force it cannot carry (none reads
    ``0 <= 0``). Cached per ``(model, rho, carries)``; read-only.
    """
    _check_model(model)
    return _constraint_rows(model, float(rho), carry_key(n, carries))


@lru_cache(maxsize=64)
def _constraint_rows(model: str, rho: float, key: CarryKey) -> np.ndarray:
    n = len(key)
    n_c = (2 if model == "paper" else 3) * n
    rows = []
    for i, signs in enumerate(_friction_signs(model, key)):
        row = np.zeros(n_c)
        row[n + i] = -1.0
        rows.append(row)
        for sign_t, sign_l in signs:
            row = np.zeros(n_c)
            row[n + i] = -rho
            if sign_t:
                row[i] = sign_t
            if sign_l:
                row[2 * n + i] = sign_l
            rows.append(row)
    out = np.array(rows)
    out.setflags(write=False)
    return out


def _friction_signs(model: str, key: CarryKey) -> list[list[tuple[float, float]]]:
    """Per contact, the signs ``(s_T, s_L)`` of its friction rows ``s_T T + s_L L <= rho N``.

    0 for a direction it does not carry; no rows for a contact that carries neither.
    """
    out = []
    for carries_t, carries_l in key:
        signs_t = (1.0, -1.0) if carries_t else (0.0,)
        signs_l = (1.0, -1.0) if carries_l and model != "paper" else (0.0,)
        out.append([(st, sl) for st in signs_t for sl in signs_l if st or sl])
    return out


def normal_rows(rows: np.ndarray, n: int) -> np.ndarray:
    """(m,) bool: which rows of :func:`constraint_rows` are the normal-force rows ``-N_i <= 0``.

    The rows that read no traction or side force (every friction row reads one).
    """
    rows = np.asarray(rows)
    return ~np.any(np.delete(rows, np.s_[n:2 * n], axis=1) != 0.0, axis=1)


def constraint_names(model: str, wheel_names: Sequence[str], normal_floor: str = "0",
                     carries: Carries = None) -> tuple[str, ...]:
    """Names of the rows of :func:`constraint_rows`, in the same order.

    ``"<wheel>: N >= <normal_floor>"``, ``"<wheel>: +T <= rho N"``, ``"<wheel>: +T -L <= rho N"``.
    """
    _check_model(model)
    names = tuple(wheel_names)
    return _constraint_names(model, names, normal_floor, carry_key(len(names), carries))


@lru_cache(maxsize=16)
def _constraint_names(model: str, wheel_names: tuple[str, ...], normal_floor: str,
                      key: CarryKey) -> tuple[str, ...]:
    def term(sign: float, force: str) -> str:
        return f"{'+' if sign > 0 else '-'}{force}" if sign else ""

    names = []
    for wheel, signs in zip(wheel_names, _friction_signs(model, key), strict=True):
        names.append(f"{wheel}: N >= {normal_floor}")
        names += [f"{wheel}: {' '.join(filter(None, (term(st, 'T'), term(sl, 'L'))))} <= rho N"
                  for st, sl in signs]
    return tuple(names)


@dataclass(frozen=True)
class ContactForces:
    """Wheel forces at one state and the stability constraints ``G u <= h``.

    For ``paper``, ``lateral`` and ``compliant`` the forces are affine in the control:
    ``C(u) = offset + gain @ u``. For ``cwc``, ``offset + gain @ u`` is the minimum-norm
    distribution (the lateral model's) and :meth:`forces` the least-norm one within the friction
    pyramids (:func:`cone_distribution`) where one exists.

    Attributes
    ----------
    contact : ContactModel
        Contact model, friction and cut-off.
    matrix : np.ndarray
        ``A`` (6 x 2n or 6 x 3n), zero columns for the directions a contact does not carry.
    rank : int
        Rank of ``A`` kept by the truncated pseudo-inverse (``compliant``: of ``A S``).
    singular_values : np.ndarray
        Singular values of ``A`` (``compliant``: of ``A S``, ``S = K^{1/2}`` [N^0.5 m^-0.5]).
    wrench : Wrench
        Required wrench ``D(u)``.
    offset, gain : np.ndarray
        ``c0`` (n_C,) [N] and ``K`` (n_C, n_u).
    constraints : Constraints
        Stability constraints ``G u <= h`` (eq. 33) with their row names.
    carries : CarryKey
        What each of the ``n`` contacts carries, ``(T_i, L_i)`` (:attr:`Wheels.carries`).
    facets : np.ndarray or None
        ``cwc``: the cone's unit facet rows ``F`` (m, 6), ``G = F J``, ``h = -F D0``.
    """

    contact: ContactModel
    matrix: np.ndarray
    rank: int
    singular_values: np.ndarray
    wrench: Wrench
    offset: np.ndarray
    gain: np.ndarray
    constraints: Constraints
    carries: CarryKey
    facets: np.ndarray | None = None
    _inside: dict[bytes, np.ndarray | None] = field(
        default_factory=dict, init=False, repr=False, compare=False)

    @property
    def G(self) -> np.ndarray:  # noqa: N802 - the name of the math
        """Stability constraint matrix (m, n_u)."""
        return self.constraints.G

    @property
    def h(self) -> np.ndarray:
        """Stability constraint bounds (m,) [N] (``cwc``: [N] or [N m], see ``facets``)."""
        return self.constraints.h

    @property
    def model(self) -> str:
        """Name of the contact model."""
        return self.contact.name

    @property
    def rho(self) -> float:
        """Friction coefficient."""
        return self.contact.rho

    @property
    def n_contacts(self) -> int:
        """Number of contacts ``n``."""
        return len(self.carries)

    def minimum_norm(self, u: np.ndarray) -> np.ndarray:
        """``A^+ D(u)`` in the model's order ``[T, N(, L)]`` [N] (affine in ``u``).

        ``compliant``: the stiffness-weighted one, ``S (A S)^+ D(u)``.

        An entry a contact does not carry is exactly 0.
        """
        return self.offset + self.gain @ np.asarray(u, dtype=float)

    def forces(self, u: np.ndarray) -> np.ndarray:
        """``C(u)`` in the model's order ``[T, N(, L)]`` [N].

        ``cwc``: the least-norm ``C`` within the friction pyramids with ``A C = D(u)`` when
        ``u`` is stable, else the minimum-norm one (which then leaves a pyramid).
        ``compliant``: the springs' ``C``; where it leaves a pyramid and ``u`` is stable, the
        friction shares the tangential load: the tangential forces nearest the springs' within
        the pyramids of the same normals (:func:`shared_distribution`).
        """
        if self.facets is not None:
            inside = self.distribution(u)
        elif self.model == "compliant":
            inside = self._shared(u)
        else:
            inside = None
        return self.minimum_norm(u) if inside is None else inside

    def _shared(self, u: np.ndarray) -> np.ndarray | None:
        springs = self.minimum_norm(u)
        rows = constraint_rows("compliant", self.rho, self.n_contacts, self.carries)
        size = 1e-9 * (1.0 + float(np.abs(springs).max()))
        if np.max(rows @ springs) <= size or not self.feasible(u):
            return None
        u = np.asarray(u, dtype=float)
        key = u.tobytes()
        if key not in self._inside:
            self._inside[key] = shared_distribution(self.matrix, springs, self.rho,
                                                    carries=self.carries)
        return self._inside[key]

    def distribution(self, u: np.ndarray) -> np.ndarray | None:
        """``cwc``: the least-norm ``C`` within the pyramids for ``u``, or None.

        :func:`cone_distribution`, solved once per control; None if the QP finds none. For
        the other models, the minimum-norm forces :meth:`minimum_norm`.
        """
        if self.facets is None:
            return self.minimum_norm(u)
        u = np.asarray(u, dtype=float)
        key = u.tobytes()
        if key not in self._inside:
            self._inside[key] = cone_distribution(self.matrix, self.wrench(u), self.rho,
                                                  carries=self.carries)
        return self._inside[key]

    def traction(self, u: np.ndarray) -> np.ndarray:
        """``T_i`` (n,) [N], positive pushes the robot forward (0 where not carried)."""
        return self.forces(u)[:self.n_contacts]

    def normal(self, u: np.ndarray) -> np.ndarray:
        """``N_i`` (n,) [N]."""
        n = self.n_contacts
        return self.forces(u)[n:2 * n]

    def lateral(self, u: np.ndarray) -> np.ndarray:
        """``L_i`` (n,) [N] along the wheel axes (0 for the paper model and where not carried)."""
        n = self.n_contacts
        return self.forces(u)[2 * n:3 * n] if self.model != "paper" else np.zeros(n)

    def residual(self, u: np.ndarray) -> float:
        """``||A C(u) - D(u)||`` [N, N m mixed]: the part of ``D`` the contacts cannot apply."""
        return float(np.linalg.norm(self.matrix @ self.forces(u) - self.wrench(u)))

    def margins(self, u: np.ndarray) -> np.ndarray:
        """``h - G u`` [N]: every entry >= 0 iff ``u`` is stable."""
        return self.constraints.margins(u)

    def feasible(self, u: np.ndarray) -> bool:
        """Whether ``u`` satisfies every stability constraint (eq. 33)."""
        return self.constraints.feasible(u)


def cone_distribution(matrix: np.ndarray, wrench: np.ndarray, rho: float, *,
                      carries: Carries = None, tolerance: float = 1e-6,
                      min_normal: float = 0.0) -> np.ndarray | None:
    """The least-norm ``C = [T, N, L]`` [N] with ``A C = D`` within the friction pyramids.

    A QP (daqp through :func:`casadi.conic`) over the entries the contacts carry
    (``carries`` (n, 2) bool, default all; ``A`` 6 x 3n): minimise ``|C|^2`` subject to
    ``A C = wrench``, the rows of :func:`constraint_rows` and ``N_i >= min_normal`` [N]; the
    entries not carried are exactly 0. Returns None when no such ``C`` exists (the QP fails,
    or its answer misses ``A C = D``, a row or the floor by more than ``tolerance`` times the
    wrench's size).
    """
    matrix = np.asarray(matrix, dtype=float)
    wrench = np.asarray(wrench, dtype=float)
    n = contact_count(matrix.shape[1], lateral=True)
    key = carry_key(n, carries)
    carried = carried_columns(key, lateral=True)
    rows = constraint_rows("cwc", float(rho), n, key)[:, carried]
    n_vars = int(np.count_nonzero(carried))
    solver = _distribution_qp(n_vars, rows.shape[0])
    bounds = np.concatenate([wrench, np.zeros(rows.shape[0])])
    lower = np.concatenate([wrench, np.full(rows.shape[0], -np.inf)])
    lower_forces = np.full(3 * n, -np.inf)
    lower_forces[n:2 * n] = min_normal
    lower_forces = lower_forces[carried]
    try:
        solution = solver(h=np.eye(n_vars), g=np.zeros(n_vars),
                          a=np.vstack([matrix[:, carried], rows]), lba=lower, uba=bounds,
                          lbx=lower_forces, ubx=np.full(n_vars, np.inf))
    except RuntimeError:
        return None
    if not solver.stats().get("success", False):
        return None
    forces = np.zeros(3 * n)
    forces[carried] = np.asarray(solution["x"], dtype=float).ravel()
    size = tolerance * (1.0 + float(np.linalg.norm(wrench)))
    if (np.max(np.abs(matrix @ forces - wrench)) > size or np.max(rows @ forces[carried]) > size
            or np.min(forces[n:2 * n]) < min_normal - size):
        return None
    return forces


def shared_distribution(matrix: np.ndarray, springs: np.ndarray, rho: float, *,
                        carries: Carries = None, tolerance: float = 1e-6) -> np.ndarray | None:
    """The tangential forces nearest the springs' within the pyramids of the same normals.

    ``springs`` (3n,) [N], ``C = [T, N, L]`` of the ``compliant`` model. A QP (daqp) over the
    carried ``T``, ``L``: minimise ``|(T, L) - (T, L)_springs|^2`` subject to the same wrench
    (``A C = A springs``) and ``s_T T_i + s_L L_i <= rho N_i`` with the springs' ``N``. None
    where no such forces exist (then the state is not stable) or the QP fails.
    """
    matrix = np.asarray(matrix, dtype=float)
    springs = np.asarray(springs, dtype=float)
    n = contact_count(matrix.shape[1], lateral=True)
    key = carry_key(n, carries)
    carried = carried_columns(key, lateral=True).copy()
    carried[n:2 * n] = False  # the normals stay the springs'
    rows = constraint_rows("compliant", float(rho), n, key)
    normals = springs[n:2 * n]
    bound = -(rows[:, n:2 * n] @ normals)  # rows (tangential part) . tau <= -rho-part . N
    tangential = rows[:, carried]
    n_vars = int(np.count_nonzero(carried))
    wrench = matrix @ springs - matrix[:, n:2 * n] @ normals
    # the tangential columns span fewer than six wrenches (none along a plane's normal): keep
    # the equations of their range, or the QP reads 0 = 1e-15 as infeasible
    basis, sigma, _ = np.linalg.svd(matrix[:, carried])
    kept = basis[:, sigma > 1e-9 * sigma[0]].T
    equations = kept @ matrix[:, carried]
    target = kept @ wrench
    solver = _shared_qp(n_vars, equations.shape[0], tangential.shape[0])
    try:
        solution = solver(h=np.eye(n_vars), g=-springs[carried],
                          a=np.vstack([equations, tangential]),
                          lba=np.concatenate([target, np.full(tangential.shape[0], -np.inf)]),
                          uba=np.concatenate([target, bound]),
                          lbx=np.full(n_vars, -np.inf), ubx=np.full(n_vars, np.inf))
    except RuntimeError:
        return None
    if not solver.stats().get("success", False):
        return None
    out = springs.copy()
    out[carried] = np.asarray(solution["x"], dtype=float).ravel()
    size = tolerance * (1.0 + float(np.abs(springs).max()))
    if (np.max(np.abs(matrix @ out - matrix @ springs)) > size
            or np.max(rows @ out) > size):
        return None
    return out


@lru_cache(maxsize=16)
def _shared_qp(n_vars: int, n_equations: int, n_rows: int) -> Any:
    import casadi

    return casadi.conic("compliant_shared", "daqp",
                        {"h": casadi.Sparsity.dense(n_vars, n_vars),
                         "a": casadi.Sparsity.dense(n_equations + n_rows, n_vars)},
                        {"error_on_fail": False})


@lru_cache(maxsize=16)
def _distribution_qp(n_vars: int, n_rows: int) -> Any:
    import casadi

    return casadi.conic("cwc_distribution", "daqp",
                        {"h": casadi.Sparsity.dense(n_vars, n_vars),
                         "a": casadi.Sparsity.dense(6 + n_rows, n_vars)},
                        {"error_on_fail": False})


@lru_cache(maxsize=16)
def _facet_names(count: int) -> tuple[str, ...]:
    return tuple(f"wrench cone facet {k}" for k in range(count))


def solve_contact(matrix: np.ndarray, wrench: Wrench, contact: ContactModel,
                  wheels: Wheels, gaps: np.ndarray | None = None) -> ContactForces:
    """Forces ``C = A^+ D`` (eq. 29-30, 37-38) and the constraints ``G u <= h`` (eq. 33).

    ``matrix`` is ``A`` of :func:`contact_matrix` for ``contact.name`` and ``wheels`` (what
    each contact carries; their names name the constraint rows); ``gaps`` (n,) [m] the
    posture's contact heights above the ground (the ``compliant`` model's twist preload).
    """
    return solve_contact_batch(np.asarray(matrix)[None], [wrench], contact, wheels,
                               None if gaps is None else np.asarray(gaps)[None])[0]


def contact_matrix_batch(terrain_normals: np.ndarray, points: np.ndarray, com: np.ndarray,
                         rotation: np.ndarray, model: str = DEFAULT_CONTACT_MODEL,
                         carries: Carries = None) -> np.ndarray:
    """``A`` of eq. 28 for ``k`` poses at once, shape (k, 6, 2n or 3n).

    The batched :func:`contact_frames` then :func:`contact_matrix`: ``terrain_normals`` and
    ``points`` (k, n, 3), ``com`` (k, 3), ``rotation`` (k, 3, 3), ``carries`` (n, 2).
    """
    _check_model(model)
    axle = rotation[:, :, 1]  # (k, 3)
    cross = _cross_last(np.broadcast_to(axle[:, None, :], terrain_normals.shape),
                        terrain_normals)
    tractions = cross / np.linalg.norm(cross, axis=2, keepdims=True)
    levers = points - com[:, None, :]
    directions = [tractions, terrain_normals]
    if model != "paper":
        directions.append(_cross_last(terrain_normals, tractions))
    forces = np.concatenate(directions, axis=1)  # (k, n_C, 3) in C order
    lever_rows = np.concatenate([levers] * len(directions), axis=1)
    matrices = np.concatenate([forces, _cross_last(lever_rows, forces)], axis=2)
    return _zero_uncarried(matrices.transpose(0, 2, 1), model, points.shape[1], carries)


def _cross_last(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the last axis (same formula as :func:`mm_fac.vectors.cross`)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def truncated_pinv_batch(matrices: np.ndarray, rcond: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`truncated_pinv` of a stack (k, 6, n): inverses (k, n, 6), ranks (k,), sigmas (k, 6).

    Each matrix keeps its own singular values above ``rcond * sigma_max`` (its own rank).
    """
    u, sigma, vt = np.linalg.svd(matrices, full_matrices=False)
    keep = sigma > rcond * sigma[:, :1]
    divisor = np.where(keep, sigma, np.inf)  # a dropped value contributes exactly 0
    return _compose(u, divisor, vt), np.count_nonzero(keep, axis=1), sigma


def _compose(u: np.ndarray, divisor: np.ndarray, vt: np.ndarray) -> np.ndarray:
    """``V diag(1 / divisor) U^T`` for a stack of SVDs (``inf``: the value is dropped)."""
    return (vt.transpose(0, 2, 1) / divisor[:, None, :]) @ u.transpose(0, 2, 1)


def smooth_pinv_batch(matrices: np.ndarray, rcond: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothly truncated pseudo-inverses of a stack (k, 6, n) (see :class:`ContactModel`).

    Singular value ``s`` is inverted as ``w / s``, ``w = 3 t^2 - 2 t^3`` with ``t = s / c - 1``
    clipped to ``[0, 1]``, ``c = rcond * sigma_max``. The "rank" returned counts ``s > c``.
    Returns inverses (k, n, 6), ranks (k,), sigmas (k, 6).
    """
    u, sigma, vt = np.linalg.svd(matrices, full_matrices=False)
    cut = rcond * sigma[:, :1]
    t = np.clip(sigma / cut - 1.0, 0.0, 1.0)
    weight = t * t * (3.0 - 2.0 * t)
    divisor = np.divide(sigma, weight, out=np.full_like(sigma, np.inf), where=weight > 0)
    return _compose(u, divisor, vt), np.count_nonzero(sigma > cut, axis=1), sigma


def pseudo_inverse_batch(matrices: np.ndarray, contact: ContactModel
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inverses of ``contact.inverse``: :func:`truncated_pinv_batch` or the smooth one."""
    if contact.inverse == "smooth":
        return smooth_pinv_batch(matrices, contact.rcond)
    return truncated_pinv_batch(matrices, contact.rcond)


def stiffness_scale(wheels: Wheels) -> np.ndarray:
    """``S = K^{1/2}`` of the ``compliant`` model: (3n,) [(N/m)^0.5] in ``C`` order ``[T, N, L]``.

    The square roots of :attr:`Wheels.stiffness` (n, 3), ``(k_t, k_n, k_l)`` per contact.
    """
    return np.sqrt(np.asarray(wheels.stiffness, dtype=float).T.reshape(-1))


def compliant_rows(matrix: np.ndarray, rho: float, carries: Carries = None) -> np.ndarray:
    """Rows ``S`` (n + k, 3n) of the ``compliant`` model's stability, ``S C <= 0``, at one pose.

    The springs set the normal forces (``N_i >= 0``: the first ``n`` rows); the tangential
    forces are then whatever the drive and the friction allow: the wheels slip until the
    others take the load, so the condition is that *some* ``T``, ``L`` within the pyramids
    ``|T_i| + |L_i| <= rho N_i`` of these normals apply what the normals do not,
    ``D - A_N N`` (:func:`~mm_fac.physics.wrench_cone.friction_facets` ``F``). As
    ``D = A C``, ``[D - A_N N; N] = Q C`` with ``Q`` = (``A`` without its normal columns;
    the normals' selector): the rows ``F Q``, linear in ``C``, so in the control.
    """
    matrix = np.asarray(matrix, dtype=float)
    n = matrix.shape[1] // 3
    facets = friction_facets(matrix, rho, carries)
    tangential = matrix.copy()
    tangential[:, n:2 * n] = 0.0
    selector = np.zeros((n, 3 * n))
    selector[:, n:2 * n] = np.eye(n)
    normal = -selector
    return np.vstack([normal, facets[:, :6] @ tangential + facets[:, 6:] @ selector])


@lru_cache(maxsize=64)
def compliant_names(wheel_names: tuple[str, ...], facets: int) -> tuple[str, ...]:
    """Names of :func:`compliant_rows`: ``"<wheel>: N >= 0"``, then ``"friction facet k"``."""
    return tuple(f"{w}: N >= 0" for w in wheel_names) + tuple(
        f"friction facet {k}" for k in range(facets))


def _twist_forces(matrices: np.ndarray, scaled: np.ndarray, scaled_inverse: np.ndarray,
                  scale: np.ndarray, carried: np.ndarray, gaps: np.ndarray, n: int
                  ) -> np.ndarray:
    """The ``compliant`` forces (k, n_C) [N] of the springs' preload where the ground twists.

    Contact ``i`` stands ``gaps[:, i]`` [m] above the ground at the posture (eq. 3's
    least-squares fit: four contacts on a twisted surface cannot all touch), so its spring is
    pressed in by ``c_i = -gap_i n_z`` along its normal. With ``c0`` those preloads (zero
    tangential), the chassis settles where ``A C = D`` with ``C = K (c0 - A^T delta)``: the
    part of ``K c0`` the chassis cannot relieve by moving, ``S (I - M^+ M) S c0``,
    ``M = A S``. It applies no net wrench (``A`` of it is 0) and adds to ``S M^+ D``.
    """
    count, n_forces = matrices.shape[0], matrices.shape[2]
    gaps = np.asarray(gaps, dtype=float).reshape(count, n)
    preload = np.zeros((count, n_forces))
    preload[:, n:2 * n] = -gaps * matrices[:, 2, n:2 * n]  # along each normal
    pressed = preload[:, carried] * scale
    relieved = np.einsum("kcj,kj->kc", scaled_inverse,
                         np.einsum("kjc,kc->kj", scaled, pressed))
    out = np.zeros((count, n_forces))
    out[:, carried] = scale * (pressed - relieved)
    return out


def solve_contact_batch(matrices: np.ndarray, wrenches: Sequence[Wrench], contact: ContactModel,
                        wheels: Wheels, gaps: np.ndarray | None = None
                        ) -> list[ContactForces]:
    """:func:`solve_contact` of ``k`` states at once (eq. 29-33, 37-38).

    ``matrices`` (k, 6, n_C) from :func:`contact_matrix_batch`, one required wrench per state.
    The pseudo-inverse is that of the columns the contacts carry (the others are zero): the
    same minimum-norm ``C``, with exactly 0 in the entries not carried. Its singular values
    are those of ``A`` (six; zero columns add none). ``compliant``: the carried columns are
    scaled by ``S = K^{1/2}`` (:func:`stiffness_scale`) and the inverse is ``S (A S)^+``;
    ``gaps`` (k, n) [m], the posture's contact heights above the ground, add the springs'
    preload where the ground twists under the contacts (:func:`_twist_forces`; the other
    models ignore them).
    """
    n_forces = contact.n_forces(wheels.n)
    if matrices.ndim != 3 or matrices.shape[1:] != (6, n_forces):
        raise InputError(f"A must be 6 x {n_forces} for the {contact.name!r} model and "
                         f"{wheels.n} contacts, got {matrices.shape[1:]}")
    key = carry_key(wheels.n, wheels.carries)
    carried = carried_columns(key, contact.name != "paper")
    carried_matrices = matrices[:, :, carried]
    twist = None
    if contact.name == "compliant":
        scale = stiffness_scale(wheels)[carried]
        scaled = carried_matrices * scale
        scaled_inverse, ranks, carried_sigma = pseudo_inverse_batch(scaled, contact)
        carried_inverse = scaled_inverse * scale[:, None]
        if gaps is not None:
            twist = _twist_forces(matrices, scaled, scaled_inverse, scale, carried, gaps,
                                  wheels.n)
    else:
        carried_inverse, ranks, carried_sigma = pseudo_inverse_batch(carried_matrices, contact)
    inverse = np.zeros((matrices.shape[0], n_forces, 6))
    inverse[:, carried] = carried_inverse
    sigma = np.zeros((matrices.shape[0], 6))
    sigma[:, :carried_sigma.shape[1]] = carried_sigma
    wrench_offsets = np.stack([w.offset for w in wrenches])
    wrench_gains = np.stack([w.gain for w in wrenches])
    offsets = np.einsum("kcj,kj->kc", inverse, wrench_offsets)
    if twist is not None:
        offsets = offsets + twist
    gains = inverse @ wrench_gains
    if contact.name == "cwc":  # the cone's facets on D(u): rows differ in number per state
        facets = [cone_facets(m, contact.rho, key) for m in matrices]
        constraints = [Constraints(f @ wrench_gains[i], -(f @ wrench_offsets[i]),
                                   _facet_names(f.shape[0])) for i, f in enumerate(facets)]
    elif contact.name == "compliant":  # springs' normals, friction within the limits
        state_rows = [compliant_rows(m, contact.rho, key) for m in matrices]
        facets = [None] * len(wrenches)
        constraints = [Constraints(r @ gains[i], -(r @ offsets[i]),
                                   compliant_names(tuple(wheels.names), r.shape[0] - wheels.n))
                       for i, r in enumerate(state_rows)]
    else:  # the pyramid rows on C(u), every state at once
        rows = constraint_rows(contact.name, contact.rho, wheels.n, key)
        g_rows = rows @ gains  # (k, m, n_u)
        h_rows = -np.einsum("rc,kc->kr", rows, offsets)
        names = constraint_names(contact.name, wheels.names, "0", key)
        facets = [None] * len(wrenches)
        constraints = [Constraints(g_rows[i], h_rows[i], names) for i in range(len(wrenches))]
    return [ContactForces(contact=contact, matrix=matrices[i], rank=int(ranks[i]),
                          singular_values=sigma[i], wrench=wrenches[i], offset=offsets[i],
                          gain=gains[i], constraints=constraints[i], carries=key,
                          facets=facets[i])
            for i in range(matrices.shape[0])]


_DEFAULT_MODEL = ContactModel()
"""What ``contact_model=None`` means (built once: a map is built for every planner child)."""
