"""Exceptions of mm_fac: one root, subclasses that carry the offending values."""

from __future__ import annotations


class MmFacError(Exception):
    """Root of every error mm_fac raises on purpose."""


class InputError(MmFacError, ValueError):
    """An argument is outside what the function accepts; the message names it."""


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


class PostureError(MmFacError):
    """The exact posture solve did not converge."""
