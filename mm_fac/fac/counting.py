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
integer (see :mod:`mm_fac.fac.kernels` for how) in a few milliseconds for ``100**4`` points.

Budget: the exact counters refuse grids whose cost estimate (:func:`count_work`) exceeds
:data:`COUNT_LIMITS` with :class:`~mm_fac.errors.GridTooLargeError`, before doing any work, so
that e.g. a free 6-joint arm's ``100**8`` grid fails at once instead of running for days.
"""

from typing import Literal

import numpy as np

from mm_fac.errors import InputError
from mm_fac.fac.box import feasible_box
from mm_fac.fac.grid import (
    COUNT_LIMITS,
    AccelerationGrid,
    check_count_budget,
    check_problem,
    count_work,
    feasible_points,
)
from mm_fac.fac.kernels import count_columns

__all__ = [
    "REJECTION_DRAWS",
    "count",
    "count_brute",
    "count_fast",
    "feasible_mask_2d",
    "sample_feasible",
]

_BRUTE_CHUNK = 4_000_000  # grid points evaluated at once by count_brute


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
    total = count_columns(g_arr, h_arr, packed, npts, col_lo, col_hi, store)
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
    if count_work(grid.points, "fast") > COUNT_LIMITS["fast"]:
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


REJECTION_DRAWS = 1_000_000
"""Most grid points :func:`sample_feasible` draws beyond the exact budget."""


def _sample_by_rejection(G: np.ndarray, h: np.ndarray, grid: AccelerationGrid, n: int,  # noqa: N803
                         seed: int) -> np.ndarray:
    """Up to ``n`` distinct feasible grid points, in C order of their indices.

    Drawn uniformly from the certified bounding box of the feasible set
    (:func:`mm_fac.fac.box.feasible_box`).
    """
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
