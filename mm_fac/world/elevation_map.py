"""Gridded elevation maps: heights on a regular grid (NaN = unknown), quintic splines (C4)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mm_fac.errors import TerrainError, UnknownGroundError
from mm_fac.world.readers.raster import Raster
from mm_fac.world.terrain import Terrain, broadcast_xy, format_number

__all__ = ["FIELD_FORMATS", "JACKSBORO_DEFAULT_CELL", "ElevationMap"]

FIELD_FORMATS: dict[str, str] = {".tif": "GeoTIFF", ".tiff": "GeoTIFF", ".las": "point cloud",
                                 ".laz": "point cloud", ".bag": "grid_map bag",
                                 ".db3": "grid_map bag", ".mcap": "grid_map bag"}
"""File extensions of the field formats (the ``maps`` extra) -> format."""


def _field_format(path: str) -> str | None:
    """The field format of ``path`` (a ROS 2 bag may be a folder), or None for arrays."""
    if os.path.isdir(path):
        return "grid_map bag"
    return FIELD_FORMATS.get(os.path.splitext(path)[1].lower())

#: Default horizontal size of one Jacksboro DEM cell after rescaling, in [m]. The full map is
#: then 40.2 m x 34.3 m, the 1.2 m robot spans 12 cells and the fault's ridges are a few metres.
JACKSBORO_DEFAULT_CELL = 0.1
_JACKSBORO_FILE = "jacksboro_fault_dem.npz"
_EARTH_RADIUS = 6_371_000.0  # [m], spherical model, only to convert arc-seconds to metres



class ElevationMap(Terrain):
    """A gridded elevation map interpolated by quintic splines (C4, exact at the nodes).

    ``heights[iy, ix]`` is the height at ``x = origin[0] + ix * spacing[0]``,
    ``y = origin[1] + iy * spacing[1]`` (rows = y, as in an image with its origin at the lower
    left). The map covers ``[origin, origin + (n - 1) * spacing]`` on each axis; queries
    outside raise :class:`OutOfMapError`.

    **Interpolant.** A map of at most :attr:`SINGLE_PATCH` cells along both axes is one
    :class:`scipy.interpolate.RectBivariateSpline` (``kx = ky = 5``, ``s = 0``). A larger one
    is split into patches of :attr:`PATCH_CORE` cells plus a halo of :attr:`PATCH_HALO`
    cells, each its own interpolating quintic spline, built on first use and kept in an LRU
    cache, blended by a C4 partition of unity (:mod:`mm_fac.world.patches`). Either way the
    interpolant equals the heights at the nodes, and it and all its partial derivatives up to
    total order 4 (the jet's third order included) are continuous everywhere, across patch
    borders included; fifth derivatives jump.

    **Unknown ground.** NaN heights are unknown cells. For fitting only they are replaced by
    the nearest known height. A query at ``(x, y)`` in cell ``(i, j)`` (``i = floor((y - y0)
    / dy)``, ``j = floor((x - x0) / dx)``) raises :class:`UnknownGroundError` if an unknown
    cell lies in rows ``i - 5 .. i + 6`` and columns ``j - 5 .. j + 6``, i.e. within
    ``degree + 1 = 6`` cells of the point on each axis, the support of the quintic B-splines
    that are non-zero there. Beyond that the placeholder values still have a (decaying,
    non-local) influence on the interpolating spline; :meth:`fill_holes` fills small holes
    properly.

    Parameters
    ----------
    heights
        2-D array of heights in [m], at least 6 x 6; NaN marks an unknown cell, inf is refused,
        at least one cell must be known.
    spacing
        Grid step ``(dx, dy)`` in [m], or one number for both; positive.
    origin
        World position ``(x, y)`` in [m] of ``heights[0, 0]``.
    source_spec
        Spec string this map was loaded from (set by the loaders); ``None`` for an in-memory
        map, whose :attr:`spec` then raises.
    variance
        Optional height variance in [m^2], the shape of ``heights``, ``>= 0``, NaN where
        unknown; :meth:`variance` interpolates it bilinearly.
    metadata
        Optional dict kept as :attr:`metadata` (CRS, transform, fill records ...).
    """

    DEGREE = 5
    #: Largest number of cells along each axis of a map interpolated by a single spline.
    SINGLE_PATCH = 512
    #: Core size, halo and blending half-width of a patch in cells (larger maps).
    PATCH_CORE, PATCH_HALO, PATCH_BLEND = 64, 12, 4

    def __init__(
        self,
        heights: ArrayLike,
        spacing: float | Sequence[float] = 1.0,
        origin: Sequence[float] = (0.0, 0.0),
        source_spec: str | None = None,
        variance: ArrayLike | None = None,
        metadata: dict[str, Any] | None = None,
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
        bad = np.isinf(h)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise TerrainError(
                f"ElevationMap heights has {int(bad.sum())} inf cell(s), first at "
                f"(row, col) = ({int(r)}, {int(c)})"
            )
        unknown = np.isnan(h)
        if unknown.all():
            raise TerrainError(f"ElevationMap heights are all unknown (NaN), shape {h.shape}")
        sp = np.broadcast_to(np.asarray(spacing, dtype=float), (2,)).copy()
        if not (np.all(np.isfinite(sp)) and np.all(sp > 0)):
            raise TerrainError(f"ElevationMap spacing must be positive and finite, got {sp}")
        org = np.asarray(origin, dtype=float)
        if org.shape != (2,) or not np.all(np.isfinite(org)):
            raise TerrainError(f"ElevationMap origin must be finite (x, y), got {origin!r}")
        if variance is not None:
            var = np.array(variance, dtype=float)
            if var.shape != h.shape:
                raise TerrainError(
                    f"ElevationMap variance has shape {var.shape}, heights {h.shape}"
                )
            if np.isinf(var).any() or (var < 0).any():
                raise TerrainError("ElevationMap variance must be >= 0 and not inf (NaN: unknown)")
            var.setflags(write=False)
            self._variance: NDArray[np.float64] | None = var
        else:
            self._variance = None
        self.metadata: dict[str, Any] = dict(metadata or {})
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
        self._unknown: NDArray[np.bool_] | None = None
        self._blocked: NDArray[np.bool_] | None = None
        values = h
        if unknown.any():
            from scipy import ndimage

            self._unknown = unknown
            # cell (i, j) is blocked if an unknown cell lies in rows i-5..i+6, cols j-5..j+6
            size = 2 * (self.DEGREE + 1)
            self._blocked = ndimage.maximum_filter(
                unknown, size=size, mode="constant", cval=False, origin=-1
            )
            _, (ri, ci) = ndimage.distance_transform_edt(unknown, return_indices=True)
            values = h[ri, ci]
        from mm_fac.world.patches import PatchSplines

        single = max(h.shape) <= self.SINGLE_PATCH
        core = max(h.shape) if single else self.PATCH_CORE
        self._patches = PatchSplines(values, self._xs, self._ys, core=core,
                                     halo=self.PATCH_HALO, blend=self.PATCH_BLEND)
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
        xa, ya = broadcast_xy(x, y)
        xf, yf = self._known_points(xa, ya)
        return self._patches.jet(xf, yf).reshape(xa.shape + (10,))

    def known_height(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height [m] where no unknown cell lies in the stencil, NaN where one does.

        The points :meth:`jet` would refuse with :class:`UnknownGroundError` are NaN; off
        the map it raises :class:`OutOfMapError` like :meth:`height`.
        """
        xa, ya = broadcast_xy(x, y)
        self.check_inside(xa, ya)
        xmin, xmax, ymin, ymax = self._bounds
        xf = np.clip(xa.ravel(), xmin, xmax)
        yf = np.clip(ya.ravel(), ymin, ymax)
        out = np.full(xf.shape, np.nan)
        known = np.ones(xf.shape, bool)
        if self._blocked is not None:
            rows, cols = self._cells(xf, yf)
            known = ~self._blocked[rows, cols]
        if known.any():
            out[known] = self._patches.jet(xf[known], yf[known])[:, 0]
        return out.reshape(xa.shape)

    def _known_points(
        self, xa: NDArray[np.float64], ya: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Flat, clipped query points; raises for points off the map or on unknown ground."""
        self.check_inside(xa, ya)
        xmin, xmax, ymin, ymax = self._bounds
        xf = np.clip(xa.ravel(), xmin, xmax)
        yf = np.clip(ya.ravel(), ymin, ymax)
        if self._blocked is not None:
            rows, cols = self._cells(xf, yf)
            hit = self._blocked[rows, cols]
            if hit.any():
                k = int(np.argmax(hit))
                self._raise_unknown(float(xf[k]), float(yf[k]))
        return xf, yf

    def _cells(self, xf: NDArray[np.float64], yf: NDArray[np.float64]):
        """Cell ``(row, col)`` holding each point (the last node's cell for the far edge)."""
        ny, nx = self.heights.shape
        cols = np.clip(np.floor((xf - self._xs[0]) / self.spacing[0]).astype(int), 0, nx - 1)
        rows = np.clip(np.floor((yf - self._ys[0]) / self.spacing[1]).astype(int), 0, ny - 1)
        return rows, cols

    def _raise_unknown(self, x: float, y: float) -> None:
        assert self._unknown is not None
        rows, cols = self._cells(np.array([x]), np.array([y]))
        r0, c0 = int(rows[0]), int(cols[0])
        span = self.DEGREE + 1
        window = self._unknown[max(0, r0 - span):r0 + span + 1, max(0, c0 - span):c0 + span + 1]
        rr, cc = np.nonzero(window)
        rr, cc = rr + max(0, r0 - span), cc + max(0, c0 - span)
        d2 = (self._xs[cc] - x) ** 2 + (self._ys[rr] - y) ** 2
        k = int(np.argmin(d2))
        cell = (int(rr[k]), int(cc[k]))
        raise UnknownGroundError(x, y, self._bounds, cell,
                                 (float(self._xs[cell[1]]), float(self._ys[cell[0]])))

    @property
    def known(self) -> NDArray[np.bool_]:
        """Mask of known (non-NaN) cells, shape :attr:`shape`."""
        return np.ones(self.shape, bool) if self._unknown is None else ~self._unknown

    @property
    def interpolable(self) -> NDArray[np.bool_]:
        """Mask of cells where the height can be queried, shape :attr:`shape`.

        A cell ``(i, j)`` is interpolable when no unknown cell lies in rows ``i - 5 .. i + 6``
        and columns ``j - 5 .. j + 6`` (the class docstring): a point in it raises no
        :class:`UnknownGroundError`. All True for a map without unknown cells.
        """
        return np.ones(self.shape, bool) if self._blocked is None else ~self._blocked

    @property
    def variance_layer(self) -> NDArray[np.float64] | None:
        """The variance grid [m^2] given at construction, or ``None``."""
        return self._variance

    def variance(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height variance [m^2] at ``(x, y)``: bilinear interpolation of the variance layer.

        Raises like :meth:`jet` (off the map, unknown ground); NaN where one of the four
        surrounding cells has an unknown variance; :class:`TerrainError` if the map has no
        variance layer.
        """
        if self._variance is None:
            raise TerrainError("this ElevationMap has no variance layer")
        xa, ya = broadcast_xy(x, y)
        xf, yf = self._known_points(xa, ya)
        ny, nx = self.heights.shape
        u = (xf - self._xs[0]) / self.spacing[0]
        v = (yf - self._ys[0]) / self.spacing[1]
        c = np.clip(np.floor(u).astype(int), 0, nx - 2)
        r = np.clip(np.floor(v).astype(int), 0, ny - 2)
        fu, fv = u - c, v - r
        var = self._variance
        out = ((1 - fu) * (1 - fv) * var[r, c] + fu * (1 - fv) * var[r, c + 1]
               + (1 - fu) * fv * var[r + 1, c] + fu * fv * var[r + 1, c + 1])
        return out.reshape(xa.shape)

    def fill_holes(self, max_cells: int) -> ElevationMap:
        """A new map whose small enclosed holes are filled by harmonic interpolation.

        A hole is a 4-connected region of unknown cells; it is filled if it has at most
        ``max_cells`` cells and does not touch the map's edge (it is surrounded by known
        cells). The filled heights solve Laplace's equation (5-point stencil, scipy sparse
        solve) with the known neighbours as boundary values; the variance layer, if any, is
        filled the same way. Larger or edge holes stay unknown. ``metadata["filled"]`` records
        ``{"method": "harmonic", "max_cells": .., "regions": .., "cells": ..}``.
        """
        max_cells = int(max_cells)
        if max_cells < 0:
            raise TerrainError(f"fill_holes max_cells must be >= 0, got {max_cells}")
        h = np.array(self.heights)
        var = None if self._variance is None else np.array(self._variance)
        regions = cells = 0
        if self._unknown is not None and max_cells > 0:
            from scipy import ndimage

            labels, count = ndimage.label(self._unknown)
            sizes = np.bincount(labels.ravel(), minlength=count + 1)
            edge = np.unique(np.concatenate(
                [labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
            keep = (sizes <= max_cells)
            keep[0] = False
            keep[edge] = False
            fill = keep[labels]
            regions, cells = int(keep.sum()), int(fill.sum())
            if cells:
                h = _harmonic_fill(h, fill)
                if var is not None:
                    var = _harmonic_fill(np.where(np.isnan(var) & ~fill, 0.0, var), fill,
                                         keep_nan=np.isnan(var) & ~fill)
        meta = dict(self.metadata)
        meta["filled"] = {"method": "harmonic", "max_cells": max_cells, "regions": regions,
                          "cells": cells}
        return ElevationMap(h, self.spacing, self.origin, variance=var, metadata=meta)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ElevationMap):
            return NotImplemented
        return (
            self.spacing == other.spacing
            and self.origin == other.origin
            and self.heights.shape == other.heights.shape
            and bool(np.array_equal(self.heights, other.heights, equal_nan=True))
        )

    def __hash__(self) -> int:
        return hash((self.heights.shape, self.spacing, self.origin))

    def __repr__(self) -> str:
        xmin, xmax, ymin, ymax = self._bounds
        src = f", spec={self._source_spec!r}" if self._source_spec else ""
        return (
            f"ElevationMap(shape={self.shape}, spacing={self.spacing}, x=[{xmin:.4g}, "
            f"{xmax:.4g}] m, y=[{ymin:.4g}, {ymax:.4g}] m, z=[{np.nanmin(self.heights):.4g}, "
            f"{np.nanmax(self.heights):.4g}] m{src})"
        )

    # ------------------------------------------------------------------ loaders
    @classmethod
    @classmethod
    def from_raster(cls, raster: Raster, source_spec: str | None = None, zscale: float = 1.0,
                    fill: int | None = None) -> ElevationMap:
        """The map of a reader's :class:`~mm_fac.world.readers.Raster` (NaN cells unknown).

        Its variance layer, CRS and metadata are kept (``metadata["crs"]``); ``zscale``
        multiplies the heights (the variance by its square); ``fill``: :meth:`fill_holes`.
        """
        zscale = float(zscale)
        variance = None if raster.variance is None else raster.variance * zscale**2
        metadata = {**raster.metadata, "crs": raster.crs}
        made = cls(raster.heights * zscale, raster.spacing, raster.origin,
                   source_spec=source_spec if fill is None else None, variance=variance,
                   metadata=metadata)
        if fill is None:
            return made
        filled = made.fill_holes(int(fill))
        filled._source_spec = source_spec
        return filled

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        spacing: float | Sequence[float] | None = None,
        zscale: float = 1.0,
        origin: Sequence[float] | None = None,
        fill: int | None = None,
        cell: float | None = None,
        topic: str | None = None,
    ) -> ElevationMap:
        """Load a map from a file, by its extension (NaN or nodata cells are unknown ground).

        - ``.npz`` / ``.npy``: arrays (below);
        - ``.tif`` / ``.tiff``: a GeoTIFF (:func:`~mm_fac.world.readers.read_geotiff`: its
          affine transform and CRS, world coordinates in metres of the CRS);
        - ``.las`` / ``.laz``: a point cloud binned to cells of ``cell`` [m]
          (:func:`~mm_fac.world.readers.read_point_cloud`: the median per cell, its spread as
          the variance layer);
        - ``.bag`` (ROS 1), ``.db3`` / ``.mcap`` or a bag folder (ROS 2): ETH ``grid_map``
          messages (:func:`~mm_fac.world.readers.read_grid_map`, the last message of
          ``topic``, layers ``elevation`` and ``variance``).

        The field formats need the ``maps`` extra (``pip install 'mm_fac[maps]'``) and take
        their grid from the file (``spacing`` and ``origin`` are refused for them).

        Parameters
        ----------
        path
            ``.npz`` with key ``heights`` or ``elevation`` (rows = y), optionally ``spacing``
            (one or two numbers) or ``dx``/``dy``, and ``origin``; or ``.npy`` holding the
            heights alone (then ``spacing`` is required); or a field format above.
        spacing
            Grid step in [m]; overrides the file's.
        zscale
            Factor applied to the heights [-].
        origin
            Position of ``heights[0, 0]`` in [m]; overrides the file's, default ``(0, 0)``.
        fill
            If given, :meth:`fill_holes` with this ``max_cells`` (spec key ``fill=N``).
        cell
            Cell size [m] of a point cloud (spec key ``cell=``; required for ``.las``/``.laz``).
        topic
            The grid_map topic of a bag (spec key ``topic=``; default: its only one).
        """
        p = os.fspath(path)
        if not os.path.exists(p):
            raise TerrainError(f"elevation map file {p!r} does not exist")
        field = _field_format(p)
        if field is not None:
            return cls._from_field_file(p, field, spacing, zscale, origin, fill, cell, topic)
        if cell is not None or topic is not None:
            raise TerrainError(f"elevation map {p!r}: cell= is for point clouds and topic= for "
                               "grid_map bags")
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
            raise TerrainError(f"elevation map {p!r}: unknown extension {ext!r}; use .npz, .npy, "
                               ".tif, .las, .laz, or a grid_map bag (.bag, .db3, .mcap)")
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
        if fill is None:
            return cls(heights * zscale, sp, org, source_spec=spec)
        filled = cls(heights * zscale, sp, org).fill_holes(int(fill))
        filled._source_spec = spec + f",fill={int(fill)}"
        return filled

    @classmethod
    def _from_field_file(cls, p: str, field: str, spacing: float | Sequence[float] | None,
                         zscale: float, origin: Sequence[float] | None, fill: int | None,
                         cell: float | None, topic: str | None) -> ElevationMap:
        """:meth:`from_file` of a GeoTIFF, point cloud or grid_map bag."""
        from mm_fac.world import readers

        if spacing is not None or origin is not None:
            raise TerrainError(f"elevation map {p!r}: a {field} file gives its own grid; drop "
                               "spacing= and origin=")
        if field != "point cloud" and cell is not None:
            raise TerrainError(f"elevation map {p!r}: cell= is for point clouds (.las, .laz)")
        if field != "grid_map bag" and topic is not None:
            raise TerrainError(f"elevation map {p!r}: topic= is for grid_map bags")
        spec = f"dem:{p}"
        if field == "GeoTIFF":
            raster = readers.read_geotiff(p)
        elif field == "point cloud":
            if cell is None or not cell > 0:
                raise TerrainError(f"elevation map {p!r}: a point cloud needs its cell size, "
                                   "cell=C [m] > 0 (e.g. dem:scan.laz,cell=0.1)")
            raster = readers.read_point_cloud(p, float(cell))
            spec += f",cell={format_number(float(cell))}"
        else:
            raster = readers.read_grid_map(p, topic=topic)
            if topic is not None:
                spec += f",topic={topic}"
        if float(zscale) != 1.0:
            spec += f",zscale={format_number(float(zscale))}"
        if fill is not None:
            spec += f",fill={int(fill)}"
        return cls.from_raster(raster, spec, zscale, fill)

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


def _harmonic_fill(values: NDArray[np.float64], fill: NDArray[np.bool_],
                   keep_nan: NDArray[np.bool_] | None = None) -> NDArray[np.float64]:
    """``values`` with the cells ``fill`` replaced by the discrete harmonic interpolant.

    Every ``fill`` cell has only ``fill`` or finite neighbours (holes off the edge); the
    5-point Laplacian is solved with the finite neighbours as Dirichlet values.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    rows, cols = np.nonzero(fill)
    index = -np.ones(fill.shape, dtype=int)
    index[rows, cols] = np.arange(rows.size)
    a_i, a_j, a_v = [np.arange(rows.size)], [np.arange(rows.size)], [np.full(rows.size, 4.0)]
    rhs = np.zeros(rows.size)
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        nr, nc = rows + dr, cols + dc
        inner = index[nr, nc] >= 0
        a_i.append(np.flatnonzero(inner))
        a_j.append(index[nr[inner], nc[inner]])
        a_v.append(-np.ones(int(inner.sum())))
        rhs[~inner] += values[nr[~inner], nc[~inner]]
    n = rows.size
    a = coo_matrix((np.concatenate(a_v), (np.concatenate(a_i), np.concatenate(a_j))),
                   shape=(n, n)).tocsr()
    out = np.array(values)
    out[rows, cols] = spsolve(a, rhs) if n > 1 else rhs / 4.0
    if keep_nan is not None:
        out[keep_nan] = np.nan
    return out
