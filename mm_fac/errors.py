"""Exceptions of mm_fac: one root, subclasses that carry the offending values."""

from __future__ import annotations

import math
from typing import Any


class MmFacError(Exception):
    """Root of every error mm_fac raises on purpose."""


class InputError(MmFacError, ValueError):
    """An argument is outside what the function accepts; the message names it."""


class MissingExtraError(InputError):
    """A feature needs an optional extra of the package that is not installed.

    Attributes
    ----------
    extra : str
        Name of the extra, e.g. ``"ompl"`` (``pip install 'mm_fac[ompl]'``).
    feature : str
        What asked for it, e.g. ``"planner 'ompl-rrt'"``.
    """

    def __init__(self, extra: str, feature: str):
        self.extra, self.feature = str(extra), str(feature)
        super().__init__(
            f"{self.feature} needs the optional extra [{self.extra}], which is not installed: "
            f"pip install 'mm_fac[{self.extra}]' (from a checkout: pip install "
            f"'.[{self.extra}]')"
        )


class RobotModelError(MmFacError):
    """A URDF is missing, malformed, or lacks the inertia or frames mm_fac needs."""


class TerrainError(MmFacError):
    """A terrain is malformed (bad grid, NaN/inf cells, bad spec string)."""


class OutOfMapError(TerrainError):
    """A query point lies outside an elevation map's extent."""

    def __init__(self, x: float, y: float, bounds: tuple[float, float, float, float]):
        self.x, self.y, self.bounds = float(x), float(y), tuple(float(b) for b in bounds)
        xmin, xmax, ymin, ymax = self.bounds
        super().__init__(
            f"position (x={self.x:.4g}, y={self.y:.4g}) m is outside the map "
            f"x in [{xmin:.4g}, {xmax:.4g}], y in [{ymin:.4g}, {ymax:.4g}] m"
        )


class UnknownGroundError(OutOfMapError):
    """A query's interpolation depends on an unknown (NaN) cell of an elevation map.

    Attributes
    ----------
    x, y : float
        The query point [m].
    cell : tuple of int
        ``(row, col)`` of the unknown cell nearest to it.
    cell_xy : tuple of float
        That cell's position ``(x, y)`` [m].
    """

    def __init__(self, x: float, y: float, bounds: tuple[float, float, float, float],
                 cell: tuple[int, int], cell_xy: tuple[float, float]):
        self.x, self.y, self.bounds = float(x), float(y), tuple(float(b) for b in bounds)
        self.cell = (int(cell[0]), int(cell[1]))
        self.cell_xy = (float(cell_xy[0]), float(cell_xy[1]))
        TerrainError.__init__(
            self,
            f"position (x={self.x:.4g}, y={self.y:.4g}) m depends on unknown ground: the "
            f"nearest unknown cell is (row, col) = {self.cell} at (x={self.cell_xy[0]:.4g}, "
            f"y={self.cell_xy[1]:.4g}) m",
        )


class PostureError(MmFacError):
    """The exact posture solve did not converge."""


class GridTooLargeError(InputError):
    """An exact count would take far longer than the counter's budget (:mod:`mm_fac.fac.grid`).

    Attributes
    ----------
    points : tuple of int
        Grid points per axis.
    size : int
        Total number of grid points, ``prod(points)``.
    work : int
        The counter's cost estimate for this grid (fast: columns to scan plus axis values;
        brute: grid points).
    limit : int
        The largest ``work`` the counter accepts.
    method : str
        ``"fast"`` or ``"brute"``.
    hint : str
        What to do instead (appended to the message after ``"; "``), e.g. the CLI's options.
    """

    def __init__(self, points: tuple[int, ...], work: int, limit: int, method: str,
                 hint: str = ""):
        self.points = tuple(int(n) for n in points)
        self.size = 1
        for n in self.points:
            self.size *= n
        self.work, self.limit, self.method = int(work), int(limit), str(method)
        uniform = len(set(self.points)) == 1
        shape = (f"{self.points[0]} points per axis" if uniform
                 else "x".join(map(str, self.points)) + " points")
        unit = "columns to scan" if self.method == "fast" else "points to evaluate"
        super().__init__(
            f"grid too large for the {self.method} count: {shape} in {len(self.points)} "
            f"dimensions = {_approx(self.size)} points ({_approx(self.work)} {unit}, limit "
            f"{_approx(self.limit)})" + (f"; {hint}" if hint else "")
        )

    def with_hint(self, hint: str) -> GridTooLargeError:
        """The same refusal with ``hint`` (what to do instead) in its message."""
        return GridTooLargeError(self.points, self.work, self.limit, self.method, hint)


def _approx(n: int) -> str:
    """``n`` exactly below a million, else to 3 digits (``1e20``, ``1.05e8``), any size."""
    if n < 10**6:
        return str(n)
    exponent = int(math.log10(n))
    mantissa = f"{10 ** (math.log10(n) - exponent):.3g}"
    if mantissa == "10":
        mantissa, exponent = "1", exponent + 1
    return f"{mantissa}e{exponent}"


class TrajectoryFileError(MmFacError):
    """A trajectory file exists already, is unreadable, or has an unknown format."""


class OptimizationError(MmFacError):
    """The optimisation could not be set up (e.g. no stable start) or IPOPT gave up."""


class TimeScalingError(MmFacError):
    """A time-scaling solve failed; the problem is saved as ``.npz`` at :attr:`problem_path`.

    :attr:`status` is a short code (``"infeasible"``, ``"infeasible-start"``, ``"unbounded"``,
    IPOPT's return status ...); :attr:`details` holds what the diagnosis found (JSON-ready),
    e.g. ``"grid_points"``: the grid points where the constraints cannot be met.
    """

    def __init__(self, message: str, problem_path: str | None = None,
                 status: str | None = None, details: dict[str, Any] | None = None):
        self.problem_path, self.status = problem_path, status
        self.details = dict(details or {})
        self.reason = message
        where = f" (problem saved to {problem_path})" if problem_path else ""
        super().__init__(message + where)
