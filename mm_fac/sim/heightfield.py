"""The terrain as a MuJoCo heightfield: samples on a regular grid over a rectangle.

MuJoCo stores a heightfield as ``nrow x ncol`` samples in [0, 1], rows along y (row 0 at the
rectangle's least y), columns along x; the geom at ``(cx, cy, z0)`` with ``size =
(rx, ry, rz, base)`` puts sample ``d`` at height ``z0 + d * rz`` over ``[cx - rx, cx + rx] x
[cy - ry, cy + ry]`` and draws triangles between samples (a piecewise linear surface).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.errors import InputError, OutOfMapError
from mm_fac.world.terrain import Terrain

__all__ = ["Heightfield", "sample_heightfield"]

MAX_SAMPLES_PER_SIDE = 2001
"""Most samples along a side; the cell grows beyond it (a 100 m side at 0.05 m)."""


@dataclass(frozen=True)
class Heightfield:
    """Samples of a terrain ready for :meth:`mujoco.MjSpec.add_hfield`.

    Attributes
    ----------
    samples : np.ndarray
        (nrow, ncol) heights rescaled to [0, 1], row ``i`` at ``y = y0 + i * cell``.
    center : tuple of float
        ``(cx, cy, z0)`` [m]: the geom's position (``z0`` the lowest height).
    size : tuple of float
        ``(rx, ry, rz, base)`` [m]: half extents, height range, depth of the base box.
    cell : float
        Sample spacing [m].
    unknown : int
        Samples where the terrain has no ground (unknown cells or outside a map), set to the
        lowest height minus ``pit_depth``: a pit a wheel falls into.
    """

    samples: np.ndarray
    center: tuple[float, float, float]
    size: tuple[float, float, float, float]
    cell: float
    unknown: int

    def height(self, x: float, y: float) -> float:
        """Bilinear height [m] of the samples at ``(x, y)`` (the grid's own interpolation)."""
        cx, cy, z0 = self.center
        rx, ry, rz, _ = self.size
        col = (x - (cx - rx)) / self.cell
        row = (y - (cy - ry)) / self.cell
        nrow, ncol = self.samples.shape
        c0 = int(np.clip(np.floor(col), 0, ncol - 2))
        r0 = int(np.clip(np.floor(row), 0, nrow - 2))
        fc, fr = col - c0, row - r0
        s = self.samples
        value = ((1 - fr) * ((1 - fc) * s[r0, c0] + fc * s[r0, c0 + 1])
                 + fr * ((1 - fc) * s[r0 + 1, c0] + fc * s[r0 + 1, c0 + 1]))
        return float(z0 + value * rz)


def sample_heightfield(terrain: Terrain, bounds: tuple[float, float, float, float], *,
                       cell: float = 0.05, pit_depth: float = 1.0) -> Heightfield:
    """Sample ``terrain`` over ``bounds = (x_min, x_max, y_min, y_max)`` [m] every ``cell`` [m].

    The rectangle is clipped to a map's extent; the cell grows so that no side has more than
    :data:`MAX_SAMPLES_PER_SIDE` samples. Ground the terrain does not know (an elevation map's
    unknown cells) becomes a pit ``pit_depth`` [m] below the lowest known height.
    """
    if not (np.isfinite(cell) and cell > 0):
        raise InputError(f"heightfield cell must be > 0 [m], got {cell!r}")
    x_min, x_max, y_min, y_max = (float(b) for b in bounds)
    extent = terrain.bounds
    if extent is not None:
        x_min, x_max = max(x_min, extent[0]), min(x_max, extent[1])
        y_min, y_max = max(y_min, extent[2]), min(y_max, extent[3])
    if not (x_max > x_min and y_max > y_min):
        raise InputError(f"heightfield bounds {bounds} are empty (on the terrain's extent "
                         f"{extent})")
    side = max(x_max - x_min, y_max - y_min)
    cell = max(cell, side / (MAX_SAMPLES_PER_SIDE - 1))
    ncol = int(np.ceil((x_max - x_min) / cell)) + 1
    nrow = int(np.ceil((y_max - y_min) / cell)) + 1
    xs = x_min + cell * np.arange(ncol)
    ys = y_min + cell * np.arange(nrow)
    if extent is not None:  # the last sample on the map's edge
        xs = np.minimum(xs, extent[1])
        ys = np.minimum(ys, extent[3])
    gx, gy = np.meshgrid(xs, ys)
    heights = _heights(terrain, gx, gy)
    known = np.isfinite(heights)
    if not known.any():
        raise OutOfMapError(f"the terrain has no known ground in {bounds}")
    low, high = float(heights[known].min()), float(heights[known].max())
    if not known.all():
        low -= pit_depth
    heights = np.where(known, heights, low)
    span = max(high - low, 1e-6)
    rx, ry = (ncol - 1) * cell / 2, (nrow - 1) * cell / 2
    return Heightfield(samples=(heights - low) / span,
                       center=(x_min + rx, y_min + ry, low), size=(rx, ry, span, 0.5),
                       cell=cell, unknown=int(np.count_nonzero(~known)))


def _heights(terrain: Terrain, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Heights of the grid, NaN where the terrain has none (row by row on an error)."""
    try:
        return np.asarray(terrain.height(gx, gy), dtype=float)
    except OutOfMapError:
        pass
    out = np.full(gx.shape, np.nan)
    for i in range(gx.shape[0]):
        for j in range(gx.shape[1]):
            try:
                out[i, j] = float(terrain.height(gx[i, j], gy[i, j]))
            except OutOfMapError:
                continue
    return out
