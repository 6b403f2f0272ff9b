"""The common result of the map readers: a :class:`Raster` of heights, NaN where unknown."""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mm_fac.errors import MissingExtraError, TerrainError

__all__ = ["MapFileError", "Raster", "import_extra"]


class MapFileError(TerrainError):
    """A map file is unreadable, truncated, corrupt, empty or in units mm_fac cannot use."""


@dataclass(frozen=True)
class Raster:
    """Heights on a regular grid, as read from a map file.

    Attributes
    ----------
    heights : ndarray, shape (ny, nx)
        Heights [m]; NaN = unknown cell. ``heights[iy, ix]`` is the height at
        ``x = origin[0] + ix * spacing[0]``, ``y = origin[1] + iy * spacing[1]``: rows along
        +y (north-up images are flipped), columns along +x.
    variance : ndarray, shape (ny, nx), or None
        Variance of each height [m^2] (NaN where unknown), or None when the source has none.
    spacing : tuple of float
        Cell size ``(dx, dy)`` [m], both positive.
    origin : tuple of float
        World position ``(x, y)`` [m] of the CENTRE of cell ``heights[0, 0]``, in the map's
        coordinates (the CRS for a GeoTIFF or a cloud, the bag's frame for a grid_map).
    crs : str or None
        Coordinate reference system (e.g. ``"EPSG:32633"``, or WKT), or the grid_map's frame
        id; None when unknown.
    metadata : dict
        What the reader knew: source file, reader, transform, nodata, statistic, topic, time,
        layers ...
    """

    heights: NDArray[np.float64]
    variance: NDArray[np.float64] | None
    spacing: tuple[float, float]
    origin: tuple[float, float]
    crs: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return self.heights.shape  # type: ignore[return-value]

    @property
    def xs(self) -> NDArray[np.float64]:
        """The x [m] of the cell centres, one per column."""
        return self.origin[0] + np.arange(self.heights.shape[1]) * self.spacing[0]

    @property
    def ys(self) -> NDArray[np.float64]:
        """The y [m] of the cell centres, one per row."""
        return self.origin[1] + np.arange(self.heights.shape[0]) * self.spacing[1]


def import_extra(module: str, feature: str) -> ModuleType:
    """``module`` imported, or :class:`MissingExtraError` for the ``maps`` extra."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError("maps", feature) from None
