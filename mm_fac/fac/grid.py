"""The acceleration grid, the counters' budget, and the checks every counter shares.

The grid has the paper's 100 points an axis; every counter validates its problem and tests
points by one reference expression.

A grid point with axis values ``(u_0, ..., u_{d-1})`` satisfies row ``k`` of ``G u <= h`` iff
the float64 expression ``s = G[k, 0] * u_0; s = s + G[k, 1] * u_1; ...`` evaluated strictly
left to right is ``<= h[k]`` (:func:`feasible_points`); every counter returns the number of
such points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from mm_fac.conventions import ARM_ACCEL_BOUNDS, GRID_POINTS, HEADING_ACCEL_BOUNDS, VDOT_BOUNDS
from mm_fac.errors import GridTooLargeError, InputError

__all__ = [
    "COUNT_LIMITS",
    "AccelerationGrid",
    "check_count_budget",
    "check_problem",
    "count_work",
    "feasible_points",
]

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


