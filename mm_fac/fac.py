r"""Feasible Acceleration Count (FAC): the exact number of grid controls that keep a state stable.

For one robot state the stability constraints (paper eq. 31-33) are linear in the control
vector ``u`` (``(vdot, heading_accel)`` in [m/s^2, rad/s^2], optionally followed by the arm's
joint accelerations ``(phi1_ddot, phi2_ddot)`` in [rad/s^2]):

.. math::

    G u \le h, \qquad G \in \mathbb{R}^{m \times d},\ h \in \mathbb{R}^m .

FAC is the number of points of an :class:`AccelerationGrid` satisfying every row. A grid point
with axis values ``(u_0, ..., u_{d-1})`` satisfies row ``k`` iff the float64 expression
``s = G[k, 0] * u_0; s = s + G[k, 1] * u_1; ...`` evaluated strictly left to right is
``<= h[k]``. :func:`count_brute` evaluates exactly that; :func:`count_fast` returns the same
integer (see :mod:`mm_fac._count_kernels` for how) in a few milliseconds for ``100**4`` points.

Budget: the exact counters refuse grids whose cost estimate (:func:`count_work`) exceeds
:data:`COUNT_LIMITS` with :class:`~mm_fac.errors.GridTooLargeError`, before doing any work, so
that e.g. a free 6-joint arm's ``100**8`` grid fails at once instead of running for days.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np

from mm_fac._count_kernels import count_kernel
from mm_fac.conventions import ARM_ACCEL_BOUNDS, GRID_POINTS, HEADING_ACCEL_BOUNDS, VDOT_BOUNDS
from mm_fac.errors import GridTooLargeError, InputError

__all__ = [
    "COUNT_LIMITS",
    "AccelerationGrid",
    "check_count_budget",
    "check_problem",
    "count",
    "count_brute",
    "count_fast",
    "count_work",
    "feasible_mask_2d",
    "feasible_points",
    "sample_feasible",
]

_BRUTE_CHUNK = 4_000_000  # grid points evaluated at once by count_brute
_MAX_ABS = 1e150  # larger |G|, |h| could overflow the reference sums

COUNT_LIMITS: dict[str, int] = {"fast": 10**8, "brute": 10**8}
"""Largest :func:`count_work` each exact counter accepts (module-level, may be raised).

``fast``: ``10**8`` columns, about 0.1-5 s here (1-40 ns per column, depending on how much
the kernel can prune); the planners' ``100**4`` grid is ``10**6`` columns (2-6 ms), a free
3-joint arm's ``100**5`` grid ``10**8``. ``brute``: ``10**8`` points, about 2 s for ``100**4``
(12 rows)."""


def count_work(points: tuple[int, ...] | list[int], method: str = "fast") -> int:
    """Cost estimate of an exact count on a grid with ``points`` values per axis.

    ``"fast"`` loops over every column, i.e. every combination of all axes but the last
    (``prod(points[:-1])``; the last axis is solved in closed form per column), after packing
    the axes (``len(points) * max(points)`` values). ``"brute"`` evaluates every grid point
    (``prod(points)``). Only integers are multiplied: nothing is allocated.
    """
    pts = [int(n) for n in points]
    if method == "fast":
        columns = 1
        for n in pts[:-1]:
            columns *= n
        return columns + len(pts) * max(pts, default=0)
    if method == "brute":
        size = 1
        for n in pts:
            size *= n
        return size
    raise InputError(f"method must be 'fast' or 'brute', got {method!r}")


@lru_cache(maxsize=256)
def _work(points: tuple[int, ...], method: str) -> int:
    return count_work(points, method)  # a grid is counted for every state: estimate it once


def check_count_budget(points: tuple[int, ...] | list[int], method: str = "fast") -> None:
    """Raise :class:`~mm_fac.errors.GridTooLargeError` if the count would exceed its budget.

    Compares :func:`count_work` with :data:`COUNT_LIMITS`; needs only the points per axis, so
    callers can check before building the grid or the stability map.
    """
    work = _work(tuple(points), method)
    limit = COUNT_LIMITS[method]
    if work > limit:
        raise GridTooLargeError(tuple(points), work, limit, method)


@dataclass(frozen=True)
class AccelerationGrid:
    """A rectangular grid of controls, ``numpy.linspace(lower[k], upper[k], points[k])`` per axis.

    Parameters
    ----------
    lower, upper : tuple of float
        Inclusive bounds of each axis, in the axis' unit ([m/s^2] for ``vdot``, [rad/s^2] for
        angular accelerations). ``lower[k] < upper[k]``.
    points : tuple of int
        Number of grid values on each axis, ``>= 2``.
    names : tuple of str
        Axis names, e.g. ``("vdot", "heading_accel")``.

    Raises
    ------
    InputError
        If the tuples differ in length, or an axis has ``lower >= upper``, non-finite bounds or
        fewer than 2 points (the message names the axis).
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    points: tuple[int, ...]
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        lens = {len(self.lower), len(self.upper), len(self.points), len(self.names)}
        if len(lens) != 1:
            raise InputError(
                "AccelerationGrid: lower, upper, points and names must have equal lengths, got "
                f"{len(self.lower)}, {len(self.upper)}, {len(self.points)}, {len(self.names)}"
            )
        if len(self.names) == 0:
            raise InputError("AccelerationGrid: at least one axis is required")
        object.__setattr__(self, "lower", tuple(float(v) for v in self.lower))
        object.__setattr__(self, "upper", tuple(float(v) for v in self.upper))
        object.__setattr__(self, "names", tuple(str(v) for v in self.names))
        pts = []
        for name, n in zip(self.names, self.points, strict=True):
            if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
                raise InputError(f"AccelerationGrid: axis {name!r} needs points >= 2, got {n!r}")
            pts.append(int(n))
        object.__setattr__(self, "points", tuple(pts))
        for name, lo, hi in zip(self.names, self.lower, self.upper, strict=True):
            if not (np.isfinite(lo) and np.isfinite(hi) and np.isfinite(hi - lo)):
                raise InputError(
                    f"AccelerationGrid: axis {name!r} bounds must be finite, got [{lo}, {hi}]"
                )
            if not lo < hi:
                raise InputError(
                    f"AccelerationGrid: axis {name!r} needs lower < upper, got [{lo}, {hi}]"
                )
            if max(abs(lo), abs(hi)) > _MAX_ABS:
                raise InputError(
                    f"AccelerationGrid: axis {name!r} bounds must be within +-{_MAX_ABS:g}"
                )
        for name, ax in zip(self.names, self.axes, strict=True):
            if not np.all(np.diff(ax) > 0.0):
                raise InputError(
                    f"AccelerationGrid: axis {name!r} values are not strictly increasing "
                    "(too many points for its range)"
                )

    @property
    def ndim(self) -> int:
        """Number of control axes ``d``."""
        return len(self.points)

    @property
    def size(self) -> int:
        """Number of grid points, ``prod(points)`` (a Python int)."""
        return int(np.prod(self.points, dtype=object))

    @cached_property
    def axes(self) -> tuple[np.ndarray, ...]:
        """Per-axis grid values (read-only ``numpy.linspace`` arrays), in the axis' unit."""
        out = []
        for lo, hi, n in zip(self.lower, self.upper, self.points, strict=True):
            ax = np.linspace(lo, hi, n)
            ax.flags.writeable = False
            out.append(ax)
        return tuple(out)

    @cached_property
    def _packed_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Axes packed as a ``(d, n_max)`` float64 array and the ``(d,)`` int64 point counts."""
        npts = np.asarray(self.points, dtype=np.int64)
        packed = np.zeros((self.ndim, int(npts.max())))
        for j, ax in enumerate(self.axes):
            packed[j, : ax.size] = ax
        packed.flags.writeable = False
        npts.flags.writeable = False
        return packed, npts

    @classmethod
    def base(
        cls,
        points: int = GRID_POINTS,
        vdot: tuple[float, float] = VDOT_BOUNDS,
        heading_accel: tuple[float, float] = HEADING_ACCEL_BOUNDS,
    ) -> AccelerationGrid:
        """The base's 2D grid ``(vdot [m/s^2], heading_accel [rad/s^2])`` (mm_fac.conventions)."""
        return cls(
            lower=(vdot[0], heading_accel[0]),
            upper=(vdot[1], heading_accel[1]),
            points=(points, points),
            names=("vdot", "heading_accel"),
        )

    @classmethod
    def with_arm(
        cls,
        points: int = GRID_POINTS,
        n_arm: int = 2,
        vdot: tuple[float, float] = VDOT_BOUNDS,
        heading_accel: tuple[float, float] = HEADING_ACCEL_BOUNDS,
        arm_accel: tuple[float, float] = ARM_ACCEL_BOUNDS,
        joint_names: tuple[str, ...] | None = None,
    ) -> AccelerationGrid:
        """The mobile manipulator's grid: base axes then ``n_arm`` joint accelerations [rad/s^2].

        Axis order ``(vdot, heading_accel, phi1_ddot, phi2_ddot, ...)``, ``points`` per axis;
        with ``joint_names`` the arm axes are named ``<joint>_ddot``.
        """
        if isinstance(n_arm, bool) or not isinstance(n_arm, int) or n_arm < 0:
            raise InputError(f"AccelerationGrid.with_arm: n_arm must be an int >= 0, got {n_arm!r}")
        if joint_names is not None:
            if len(joint_names) != n_arm:
                raise InputError(f"AccelerationGrid.with_arm: {len(joint_names)} joint names "
                                 f"for {n_arm} arm axes")
            return cls(lower=(vdot[0], heading_accel[0]) + (arm_accel[0],) * n_arm,
                       upper=(vdot[1], heading_accel[1]) + (arm_accel[1],) * n_arm,
                       points=(points,) * (2 + n_arm),
                       names=("vdot", "heading_accel") + tuple(f"{n}_ddot" for n in joint_names))
        return cls(
            lower=(vdot[0], heading_accel[0]) + (arm_accel[0],) * n_arm,
            upper=(vdot[1], heading_accel[1]) + (arm_accel[1],) * n_arm,
            points=(points,) * (2 + n_arm),
            names=("vdot", "heading_accel") + tuple(f"phi{i + 1}_ddot" for i in range(n_arm)),
        )

    def point(self, index: tuple[int, ...] | np.ndarray) -> np.ndarray:
        """Control values ``(d,)`` of the grid point at integer multi-index ``index``.

        Raises
        ------
        InputError
            If ``index`` has the wrong length or an entry is outside ``[0, points[k])``.
        """
        idx = np.asarray(index)
        if idx.shape != (self.ndim,) or not np.issubdtype(idx.dtype, np.integer):
            raise InputError(
                f"AccelerationGrid.point: index must be {self.ndim} integers, got {index!r}"
            )
        for name, i, n in zip(self.names, idx, self.points, strict=True):
            if not 0 <= int(i) < n:
                raise InputError(
                    f"AccelerationGrid.point: index {int(i)} of axis {name!r} outside [0, {n})"
                )
        return np.array([ax[int(i)] for ax, i in zip(self.axes, idx, strict=True)])


def check_problem(G: np.ndarray, h: np.ndarray, grid: AccelerationGrid  # noqa: N803
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``(G, h, grid)`` and return C-contiguous float64 copies of ``G`` and ``h``.

    Raises :class:`InputError` for a non-grid, shapes that do not match ``grid.ndim``, or
    non-finite or huge (beyond ``1e150``, the reference sums could overflow) entries.
    """
    if not isinstance(grid, AccelerationGrid):
        raise InputError(f"grid must be an AccelerationGrid, got {type(grid).__name__}")
    try:
        g_arr = np.array(G, dtype=np.float64, order="C")
        h_arr = np.array(h, dtype=np.float64, order="C")
    except (TypeError, ValueError) as exc:
        raise InputError(f"G and h must be numeric arrays: {exc}") from exc
    if g_arr.ndim != 2 or g_arr.shape[1] != grid.ndim:
        raise InputError(f"G must have shape (m, {grid.ndim}), got {g_arr.shape}")
    if h_arr.shape != (g_arr.shape[0],):
        raise InputError(f"h must have shape ({g_arr.shape[0]},), got {h_arr.shape}")
    if not np.all(np.isfinite(g_arr)):
        raise InputError("G must be finite (no NaN or inf)")
    if not np.all(np.isfinite(h_arr)):
        raise InputError("h must be finite (no NaN or inf)")
    if g_arr.size and np.max(np.abs(g_arr)) > _MAX_ABS:
        raise InputError(f"G entries must be within +-{_MAX_ABS:g}")
    if h_arr.size and np.max(np.abs(h_arr)) > _MAX_ABS:
        raise InputError(f"h entries must be within +-{_MAX_ABS:g}")
    return g_arr, h_arr


def _row_sums(G: np.ndarray, k: int, grids: list[np.ndarray]) -> np.ndarray:  # noqa: N803
    """Reference sum of row ``k`` on broadcast axis arrays, strictly left to right."""
    s = G[k, 0] * grids[0]
    for j in range(1, len(grids)):
        s = s + G[k, j] * grids[j]
    return s


def count_brute(G: np.ndarray, h: np.ndarray, grid: AccelerationGrid) -> int:  # noqa: N803
    """Count the grid points satisfying ``G u <= h`` by evaluating every point (the reference).

    Evaluates ``((G[k, 0] * u_0 + G[k, 1] * u_1) + G[k, 2] * u_2) + ...`` in float64, left to
    right, for every row and point, in chunks of at most a few million points (memory bounded).

    Parameters
    ----------
    G : array_like, shape (m, d)
        Constraint matrix; column ``j`` multiplies axis ``j`` of ``grid`` (units: the row's unit
        per axis unit).
    h : array_like, shape (m,)
        Right-hand sides, in the rows' units.
    grid : AccelerationGrid
        The ``d``-dimensional control grid.

    Returns
    -------
    int
        Number of feasible grid points (FAC).

    Raises
    ------
    GridTooLargeError
        If the grid exceeds the counter's budget (:func:`check_count_budget`).
    """
    g_arr, h_arr = check_problem(G, h, grid)
    check_count_budget(grid.points, "brute")
    m = g_arr.shape[0]
    d = grid.ndim
    axes = grid.axes
    if m == 0:
        return grid.size
    # split the leading axes into chunks so that one chunk holds <= _BRUTE_CHUNK points
    tail = 1
    split = d  # axes[split:] are taken whole, axes[:split] are iterated
    while split > 0 and tail * grid.points[split - 1] <= _BRUTE_CHUNK:
        split -= 1
        tail *= grid.points[split]
    total = 0
    lead_shape = grid.points[:split]
    for lead in np.ndindex(*lead_shape) if split > 0 else [()]:
        grids = []
        for j in range(d):
            shape = [1] * (d - split)
            if j < split:
                grids.append(np.float64(axes[j][lead[j]]))
            else:
                shape[j - split] = grid.points[j]
                grids.append(axes[j].reshape(shape))
        mask = np.ones(tuple(grid.points[split:]), dtype=bool)
        for k in range(m):
            s = _row_sums(g_arr, k, grids)
            mask &= s <= h_arr[k]
        total += int(np.count_nonzero(mask))
    return total


def _run_kernel(
    g_arr: np.ndarray, h_arr: np.ndarray, grid: AccelerationGrid, store: bool
) -> tuple[int, np.ndarray, np.ndarray]:
    packed, npts = grid._packed_axes
    if store:
        n_col = int(np.prod(grid.points[:-1], dtype=np.int64))
        col_lo = np.zeros(n_col, dtype=np.int32)
        col_hi = np.full(n_col, -1, dtype=np.int32)
    else:
        col_lo = np.zeros(1, dtype=np.int32)
        col_hi = np.zeros(1, dtype=np.int32)
    total = count_kernel(g_arr, h_arr, packed, npts, col_lo, col_hi, store)
    return int(total), col_lo, col_hi


def count_fast(G: np.ndarray, h: np.ndarray, grid: AccelerationGrid) -> int:  # noqa: N803
    """Count the grid points satisfying ``G u <= h``, bit-for-bit equal to :func:`count_brute`.

    Column by column: for fixed values of all axes but the last, the feasible last-axis
    indices form an interval whose ends are computed in closed form and certified against the
    reference expression (re-evaluated at ties); columns that cannot hold a feasible point are
    pruned by a conservative Fourier-Motzkin bound, and rows certified to hold on a whole
    sub-box of the grid (with a rigorous rounding-error margin) are dropped there, so that
    many-row models (``cwc``: 26-84 rows) cost little more than few-row ones. About 1-4 ms for
    a realistic ``100**4`` grid after the one-off numba compilation.

    Parameters
    ----------
    G : array_like, shape (m, d)
        Constraint matrix (see :func:`count_brute`).
    h : array_like, shape (m,)
        Right-hand sides.
    grid : AccelerationGrid
        The ``d``-dimensional control grid.

    Returns
    -------
    int
        Number of feasible grid points (FAC).

    Raises
    ------
    GridTooLargeError
        If the grid exceeds the counter's budget (:func:`check_count_budget`).
    """
    g_arr, h_arr = check_problem(G, h, grid)
    check_count_budget(grid.points, "fast")
    if g_arr.shape[0] == 0:
        return grid.size
    return _run_kernel(g_arr, h_arr, grid, store=False)[0]


def count(
    G: np.ndarray,  # noqa: N803
    h: np.ndarray,
    grid: AccelerationGrid,
    method: Literal["fast", "brute"] = "fast",
) -> int:
    """FAC of one state: the number of grid points with ``G u <= h``.

    Parameters
    ----------
    G, h, grid
        See :func:`count_brute`.
    method : {"fast", "brute"}
        :func:`count_fast` (default) or :func:`count_brute`; both return the same integer.
    """
    if method == "fast":
        return count_fast(G, h, grid)
    if method == "brute":
        return count_brute(G, h, grid)
    raise InputError(f"method must be 'fast' or 'brute', got {method!r}")


def feasible_mask_2d(
    G: np.ndarray,  # noqa: N803
    h: np.ndarray,
    grid: AccelerationGrid,
    axes: tuple[int, int] = (0, 1),
    fixed_index: dict[int, int] | tuple[int, ...] | None = None,
) -> np.ndarray:
    """Boolean feasibility of a 2D slice of the grid, for plotting.

    Parameters
    ----------
    G, h, grid
        See :func:`count_brute`.
    axes : (int, int)
        The two grid axes ``(a, b)`` spanned by the slice, ``a != b``.
    fixed_index : dict or tuple of int, optional
        Grid index of every other axis: a dict ``{axis: index}`` or a full-length tuple of
        indices (entries at ``axes`` ignored). Default: on each other axis, the index of the
        value nearest 0.

    Returns
    -------
    numpy.ndarray of bool, shape (points[a], points[b])
        ``mask[i, j]`` is True iff the point with index ``i`` on axis ``a``, ``j`` on axis ``b``
        and the fixed indices elsewhere satisfies every row (reference expression).
    """
    g_arr, h_arr = check_problem(G, h, grid)
    d = grid.ndim
    try:
        a, b = (int(v) for v in axes)
    except (TypeError, ValueError) as exc:
        raise InputError(f"axes must be two axis numbers, got {axes!r}") from exc
    if not (0 <= a < d and 0 <= b < d and a != b):
        raise InputError(f"axes must be two distinct axes in [0, {d}), got {axes!r}")
    idx = [int(np.argmin(np.abs(ax))) for ax in grid.axes]
    if fixed_index is not None:
        if isinstance(fixed_index, dict):
            items = fixed_index.items()
        else:
            if len(fixed_index) != d:
                raise InputError(f"fixed_index must have {d} entries, got {fixed_index!r}")
            items = enumerate(fixed_index)
        for j, i in items:
            j, i = int(j), int(i)
            if not 0 <= j < d:
                raise InputError(f"fixed_index: axis {j} outside [0, {d})")
            if j in (a, b):
                continue
            if not 0 <= i < grid.points[j]:
                raise InputError(
                    f"fixed_index: index {i} of axis {grid.names[j]!r} outside "
                    f"[0, {grid.points[j]})"
                )
            idx[j] = i
    grids: list[np.ndarray] = []
    for j in range(d):
        if j == a:
            grids.append(grid.axes[j].reshape(-1, 1))
        elif j == b:
            grids.append(grid.axes[j].reshape(1, -1))
        else:
            grids.append(np.float64(grid.axes[j][idx[j]]))
    mask = np.ones((grid.points[a], grid.points[b]), dtype=bool)
    for k in range(g_arr.shape[0]):
        mask &= _row_sums(g_arr, k, grids) <= h_arr[k]
    return mask


def sample_feasible(
    G: np.ndarray,  # noqa: N803
    h: np.ndarray,
    grid: AccelerationGrid,
    n: int,
    seed: int = 0,
) -> np.ndarray:
    """Up to ``n`` distinct feasible grid controls spread over the whole feasible set.

    The feasible points are enumerated in C order of their grid indices; the returned points
    have ranks ``(i * FAC + q) // k`` for ``i = 0 .. k - 1``, ``k = min(n, FAC)``, with a seeded
    random offset ``q`` in ``[0, FAC)``: evenly spaced in that order, distinct, deterministic for a
    given seed, and exact however thin the feasible set is (no coarse sub-grid is involved).

    Parameters
    ----------
    G, h, grid
        See :func:`count_brute`.
    n : int
        Number of points wanted, ``>= 0``.
    seed : int
        Seed of the offset ``q``.

    Beyond the exact counter's budget (:data:`COUNT_LIMITS`, e.g. a 6-joint arm's 100^8
    grid) the points are drawn instead: grid points uniformly at random (seeded), kept when
    feasible, until ``n`` distinct ones or :data:`REJECTION_DRAWS` draws (a feasible set
    thinner than about ``n / REJECTION_DRAWS`` of the grid may return fewer).

    Returns
    -------
    numpy.ndarray, shape (k, d)
        Control values (axis units), in enumeration order.
    """
    g_arr, h_arr = check_problem(G, h, grid)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise InputError(f"n must be an int >= 0, got {n!r}")
    if _work(grid.points, "fast") > COUNT_LIMITS["fast"]:
        return _sample_by_rejection(g_arr, h_arr, grid, int(n), seed)
    d = grid.ndim
    if g_arr.shape[0] == 0:
        g_arr = np.zeros((1, d))
        h_arr = np.zeros(1)
    total, col_lo, col_hi = _run_kernel(g_arr, h_arr, grid, store=True)
    k = min(int(n), total)
    if k == 0:
        return np.zeros((0, d))
    rng = np.random.default_rng(seed)
    q = int(rng.integers(0, total))
    ranks = (np.arange(k, dtype=np.int64) * total + q) // k
    lengths = np.maximum(col_hi.astype(np.int64) - col_lo + 1, 0)
    cum = np.cumsum(lengths)
    col = np.searchsorted(cum, ranks, side="right")
    start = cum[col] - lengths[col]
    last = col_lo[col].astype(np.int64) + (ranks - start)
    lead = np.unravel_index(col, grid.points[:-1]) if d > 1 else ()
    out = np.empty((k, d))
    for j in range(d - 1):
        out[:, j] = grid.axes[j][lead[j]]
    out[:, d - 1] = grid.axes[d - 1][last]
    return out


def feasible_points(g_arr: np.ndarray, h_arr: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Reference feasibility of the points ``u`` ``(n, d)``: ``(n,)`` bool.

    Row ``k``: ``s = G[k, 0] * u0; s = s + G[k, 1] * u1; ...; s <= h[k]`` in float64, left to
    right (numpy's elementwise ``*`` and ``+`` round each operation, no contraction), exactly
    as :func:`count_brute`; ``g_arr``, ``h_arr`` as :func:`check_problem` returns them. Points
    are dropped once a row rejects them.
    """
    n, d = u.shape
    alive = np.arange(n)
    cols = [u[:, j] for j in range(d)]
    for k in range(g_arr.shape[0]):
        s = g_arr[k, 0] * cols[0]
        for j in range(1, d):
            s = s + g_arr[k, j] * cols[j]
        keep = s <= h_arr[k]
        if not keep.all():
            alive = alive[keep]
            cols = [c[keep] for c in cols]
            if alive.size == 0:
                break
    out = np.zeros(n, dtype=bool)
    out[alive] = True
    return out


REJECTION_DRAWS = 1_000_000
"""Most grid points :func:`sample_feasible` draws beyond the exact budget."""


def _sample_by_rejection(G: np.ndarray, h: np.ndarray, grid: AccelerationGrid, n: int,  # noqa: N803
                         seed: int) -> np.ndarray:
    """Up to ``n`` distinct feasible grid points, in C order of their indices.

    Drawn uniformly from the certified bounding box of the feasible set
    (:func:`mm_fac.fac_estimate.feasible_box`).
    """
    from mm_fac.fac_estimate import feasible_box  # it imports this module

    box = feasible_box(G, h, grid)
    if box is None or n == 0:
        return np.zeros((0, grid.ndim))
    low = np.array([b[0] for b in box])
    high = np.array([b[1] for b in box]) + 1
    rng = np.random.default_rng(seed)
    found: np.ndarray = np.zeros((0, grid.ndim), dtype=np.int64)
    drawn = 0
    batch = 20_000
    while found.shape[0] < n and drawn < REJECTION_DRAWS:
        index = rng.integers(low, high, size=(batch, grid.ndim))
        drawn += batch
        values = np.column_stack([grid.axes[j][index[:, j]] for j in range(grid.ndim)])
        ok = feasible_points(G, h, values)
        found = np.unique(np.concatenate([found, index[ok]]), axis=0)
    if found.shape[0] > n:  # evenly spaced in C order, like the exact path
        found = found[(np.arange(n) * found.shape[0]) // n]
    return np.column_stack([grid.axes[j][found[:, j]] for j in range(grid.ndim)]) \
        if found.shape[0] else np.zeros((0, grid.ndim))
