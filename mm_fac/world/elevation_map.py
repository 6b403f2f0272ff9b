"""Gridded elevation maps: heights on a regular grid, interpolated by a quintic spline (C4)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mm_fac.errors import TerrainError
from mm_fac.world.terrain import JET_DERIVATIVES, Terrain, broadcast_xy, format_number

__all__ = ["JACKSBORO_DEFAULT_CELL", "ElevationMap"]

#: Default horizontal size of one Jacksboro DEM cell after rescaling, in [m]. The full map is
#: then 40.2 m x 34.3 m, the 1.2 m robot spans 12 cells and the fault's ridges are a few metres.
JACKSBORO_DEFAULT_CELL = 0.1
_JACKSBORO_FILE = "jacksboro_fault_dem.npz"
_EARTH_RADIUS = 6_371_000.0  # [m], spherical model, only to convert arc-seconds to metres



class ElevationMap(Terrain):
    """A gridded elevation map interpolated by a quintic spline (C4, exact at the nodes).

    ``heights[iy, ix]`` is the height at ``x = origin[0] + ix * spacing[0]``,
    ``y = origin[1] + iy * spacing[1]`` (rows = y, as in an image with its origin at the lower
    left). The interpolant is :class:`scipy.interpolate.RectBivariateSpline` with
    ``kx = ky = 5`` and ``s = 0``; its derivatives exist up to order 4 in each variable, so the
    third-order jet is continuous. The map covers ``[origin, origin + (n - 1) * spacing]`` on
    each axis; queries outside raise :class:`OutOfMapError`.

    Parameters
    ----------
    heights
        2-D array of heights in [m], at least 6 x 6, all finite.
    spacing
        Grid step ``(dx, dy)`` in [m], or one number for both; positive.
    origin
        World position ``(x, y)`` in [m] of ``heights[0, 0]``.
    source_spec
        Spec string this map was loaded from (set by the loaders); ``None`` for an in-memory
        map, whose :attr:`spec` then raises.
    """

    DEGREE = 5

    def __init__(
        self,
        heights: ArrayLike,
        spacing: float | Sequence[float] = 1.0,
        origin: Sequence[float] = (0.0, 0.0),
        source_spec: str | None = None,
    ):
        h = np.array(heights, dtype=float)
        if h.ndim != 2:
            raise TerrainError(f"ElevationMap heights must be a 2-D array, got shape {h.shape}")
        need = self.DEGREE + 1
        for axis, name in ((0, "y (rows)"), (1, "x (columns)")):
            if h.shape[axis] < need:
                raise TerrainError(
                    f"ElevationMap grid has {h.shape[axis]} points along {name}; a quintic "
                    f"spline needs at least {need} (shape {h.shape})"
                )
        bad = ~np.isfinite(h)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise TerrainError(
                f"ElevationMap heights has {int(bad.sum())} NaN/inf cell(s), first at "
                f"(row, col) = ({int(r)}, {int(c)})"
            )
        sp = np.broadcast_to(np.asarray(spacing, dtype=float), (2,)).copy()
        if not (np.all(np.isfinite(sp)) and np.all(sp > 0)):
            raise TerrainError(f"ElevationMap spacing must be positive and finite, got {sp}")
        org = np.asarray(origin, dtype=float)
        if org.shape != (2,) or not np.all(np.isfinite(org)):
            raise TerrainError(f"ElevationMap origin must be finite (x, y), got {origin!r}")
        h.setflags(write=False)
        self.heights = h
        self.spacing = (float(sp[0]), float(sp[1]))
        self.origin = (float(org[0]), float(org[1]))
        ny, nx = h.shape
        self._xs = self.origin[0] + np.arange(nx) * self.spacing[0]
        self._ys = self.origin[1] + np.arange(ny) * self.spacing[1]
        self._bounds = (
            float(self._xs[0]),
            float(self._xs[-1]),
            float(self._ys[0]),
            float(self._ys[-1]),
        )
        # First spline variable is y (rows), second is x (columns).
        from scipy.interpolate import RectBivariateSpline  # only elevation maps need scipy

        self._spline = RectBivariateSpline(
            self._ys, self._xs, h, kx=self.DEGREE, ky=self.DEGREE, s=0
        )
        self._source_spec = source_spec

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(ny, nx)`` (rows = y)."""
        return self.heights.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Grid extent ``(xmin, xmax, ymin, ymax)`` in [m]."""
        return self._bounds

    @property
    def spec(self) -> str:
        """Spec string of the loader call that made this map.

        Raises
        ------
        TerrainError
            For a map built from an in-memory array (save it as ``.npz`` and load it with
            ``dem:PATH`` to get a spec).
        """
        if self._source_spec is None:
            raise TerrainError(
                "this ElevationMap was built from an in-memory array and has no spec; save it "
                "with numpy.savez(path, heights=..., spacing=..., origin=...) and use 'dem:PATH'"
            )
        return self._source_spec

    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and spline derivatives to order 3 (see :meth:`Terrain.jet`)."""
        self.check_inside(x, y)
        xa, ya = broadcast_xy(x, y)
        xmin, xmax, ymin, ymax = self._bounds
        xf = np.clip(xa.ravel(), xmin, xmax)
        yf = np.clip(ya.ravel(), ymin, ymax)
        out = np.empty((xf.size, 10))
        for k, (nx_, ny_) in enumerate(JET_DERIVATIVES):
            out[:, k] = self._spline.ev(yf, xf, dx=ny_, dy=nx_)
        return out.reshape(xa.shape + (10,))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ElevationMap):
            return NotImplemented
        return (
            self.spacing == other.spacing
            and self.origin == other.origin
            and self.heights.shape == other.heights.shape
            and bool(np.array_equal(self.heights, other.heights))
        )

    def __hash__(self) -> int:
        return hash((self.heights.shape, self.spacing, self.origin))

    def __repr__(self) -> str:
        xmin, xmax, ymin, ymax = self._bounds
        src = f", spec={self._source_spec!r}" if self._source_spec else ""
        return (
            f"ElevationMap(shape={self.shape}, spacing={self.spacing}, x=[{xmin:.4g}, "
            f"{xmax:.4g}] m, y=[{ymin:.4g}, {ymax:.4g}] m, z=[{self.heights.min():.4g}, "
            f"{self.heights.max():.4g}] m{src})"
        )

    # ------------------------------------------------------------------ loaders
    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        spacing: float | Sequence[float] | None = None,
        zscale: float = 1.0,
        origin: Sequence[float] | None = None,
    ) -> ElevationMap:
        """Load a map from ``.npz`` or ``.npy``.

        Parameters
        ----------
        path
            ``.npz`` with key ``heights`` or ``elevation`` (rows = y), optionally ``spacing``
            (one or two numbers) or ``dx``/``dy``, and ``origin``; or ``.npy`` holding the
            heights alone (then ``spacing`` is required).
        spacing
            Grid step in [m]; overrides the file's.
        zscale
            Factor applied to the heights [-].
        origin
            Position of ``heights[0, 0]`` in [m]; overrides the file's, default ``(0, 0)``.
        """
        p = os.fspath(path)
        if not os.path.exists(p):
            raise TerrainError(f"elevation map file {p!r} does not exist")
        file_spacing = None
        file_origin = None
        ext = os.path.splitext(p)[1].lower()
        if ext == ".npz":
            with np.load(p) as data:
                keys = set(data.files)
                key = next((k for k in ("heights", "elevation") if k in keys), None)
                if key is None:
                    raise TerrainError(
                        f"{p!r} has keys {sorted(keys)}; expected 'heights' or 'elevation'"
                    )
                heights = np.asarray(data[key], dtype=float)
                if "spacing" in keys:
                    file_spacing = np.asarray(data["spacing"], dtype=float)
                elif "dx" in keys:
                    dx = float(data["dx"])
                    file_spacing = np.array([dx, float(data["dy"]) if "dy" in keys else dx])
                if "origin" in keys:
                    file_origin = np.asarray(data["origin"], dtype=float)
        elif ext == ".npy":
            heights = np.load(p).astype(float)
        else:
            raise TerrainError(f"elevation map {p!r}: unknown extension {ext!r}; use .npz or .npy")
        sp = spacing if spacing is not None else file_spacing
        if sp is None:
            raise TerrainError(f"elevation map {p!r} has no spacing; pass spacing= (m)")
        org = origin if origin is not None else file_origin
        org = (0.0, 0.0) if org is None else org
        zscale = float(zscale)
        spec = f"dem:{p}"
        if spacing is not None:
            s2 = np.broadcast_to(np.asarray(spacing, dtype=float), (2,))
            spec += f",spacing={format_number(s2[0])};{format_number(s2[1])}"
        if zscale != 1.0:
            spec += f",zscale={format_number(zscale)}"
        if origin is not None:
            spec += f",origin={format_number(origin[0])};{format_number(origin[1])}"
        return cls(heights * zscale, sp, org, source_spec=spec)

    @classmethod
    def from_jacksboro(
        cls,
        cell_size: float = JACKSBORO_DEFAULT_CELL,
        vertical_scale: float | None = None,
        crop: tuple[slice, slice] | None = None,
    ) -> ElevationMap:
        """Load matplotlib's Jacksboro fault DEM rescaled to robot size.

        The file (``matplotlib.cbook.get_sample_data('jacksboro_fault_dem.npz')``) holds
        344 x 403 cells of 3 arc-seconds (about 74.4 m east-west x 92.7 m north-south),
        heights 236-1076 m, first row north. The map is flipped so that rows grow northward
        (row = y), its minimum height is subtracted (z starts at 0), cells become squares of
        ``cell_size`` metres, and heights are multiplied by ``vertical_scale``.

        Parameters
        ----------
        cell_size
            Horizontal size of one cell after rescaling, in [m].
        vertical_scale
            Height factor [-]. ``None`` (default) keeps the real slopes:
            ``cell_size / sqrt(dx_m * dy_m)`` with the real cell sizes (83.0 m geometric mean;
            x-slopes then come out 0.90 x and y-slopes 1.12 x the real ones, since real cells are
            not square). Slopes do not depend on ``cell_size`` then: the steepest spline
            slope is 57 deg (at the southern edge), the steepest cell-to-cell step 47 deg,
            99.9 % of the map is below 35 deg and the median is 15 deg.
        crop
            ``(row_slice, col_slice)`` into the flipped map (row 0 = south) for a smaller map;
            the crop's first cell sits at the origin.
        """
        from matplotlib import cbook  # loader only; matplotlib is a project dependency

        cell_size = float(cell_size)
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise TerrainError(f"jacksboro cell_size must be positive, got {cell_size} m")
        with cbook.get_sample_data(_JACKSBORO_FILE) as data:  # type: ignore[attr-defined]
            elevation = np.asarray(data["elevation"], dtype=float)
            d_lat = float(data["dy"])
            d_lon = float(data["dx"])
            lat_mid = 0.5 * (float(data["ymin"]) + float(data["ymax"]))
        dy_m = math.radians(d_lat) * _EARTH_RADIUS
        dx_m = math.radians(d_lon) * _EARTH_RADIUS * math.cos(math.radians(lat_mid))
        zs = cell_size / math.sqrt(dx_m * dy_m) if vertical_scale is None else vertical_scale
        zs = float(zs)
        if not (math.isfinite(zs) and zs > 0):
            raise TerrainError(f"jacksboro vertical_scale must be positive, got {zs}")
        h = elevation[::-1]
        spec = f"dem:jacksboro,cell={format_number(cell_size)}"
        if vertical_scale is not None:
            spec += f",zscale={format_number(zs)}"
        if crop is not None:
            rows, cols = crop
            if rows.step not in (None, 1) or cols.step not in (None, 1):
                raise TerrainError(f"jacksboro crop must use unit-step slices, got {crop!r}")
            r0, r1, _ = rows.indices(elevation.shape[0])
            c0, c1, _ = cols.indices(elevation.shape[1])
            h = h[r0:r1, c0:c1]
            spec += f",rows={r0}:{r1},cols={c0}:{c1}"
        h = (h - h.min()) * zs
        return cls(h, cell_size, (0.0, 0.0), source_spec=spec)


# ---------------------------------------------------------------------- spec parsing
