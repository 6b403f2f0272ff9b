"""Lidar point clouds as LAS/LAZ (laspy, LAZ via lazrs): :func:`read_point_cloud`."""

from __future__ import annotations

import math
import os

import numpy as np
from numpy.typing import NDArray

from mm_fac.errors import InputError
from mm_fac.world.readers.raster import MapFileError, Raster, import_extra

__all__ = ["MAD_TO_SIGMA", "bin_points", "read_point_cloud"]

#: ``sigma = MAD_TO_SIGMA * MAD`` for normally distributed heights (1 / Phi^-1(3/4)).
MAD_TO_SIGMA = 1.482602218505602


def read_point_cloud(path: str | os.PathLike[str], cell: float) -> Raster:
    """Bin a LAS/LAZ cloud into a grid of ``cell`` [m] over its xy extent (:func:`bin_points`).

    Parameters
    ----------
    path
        A ``.las`` or ``.laz`` file (LAZ needs lazrs, in the ``maps`` extra).
    cell
        Cell size [m], positive.

    Returns
    -------
    Raster
        Median height per cell, robust (MAD) variance, NaN in cells without points; ``crs``
        from the file's WKT/GeoTIFF keys when laspy can parse them (needs pyproj), else None.

    Raises
    ------
    MapFileError
        Unreadable, truncated or corrupt file; a cloud without points.
    MissingExtraError
        Without laspy (or lazrs for a LAZ file).
    """
    laspy = import_extra("laspy", "read_point_cloud")
    name = os.fspath(path)
    if name.lower().endswith(".laz"):
        import_extra("lazrs", "read_point_cloud of a LAZ file")
    try:
        las = laspy.read(name)
        x, y, z = (np.asarray(las.x, float), np.asarray(las.y, float), np.asarray(las.z, float))
    except FileNotFoundError:
        raise MapFileError(f"{name}: no such file") from None
    except Exception as error:  # laspy/lazrs raise many types on corrupt/truncated input
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise MapFileError(f"{name}: not a readable LAS/LAZ file ({first})") from None
    crs = None
    try:
        parsed = las.header.parse_crs()
        crs = parsed.to_string() if parsed is not None else None
    except Exception:  # pyproj absent or keys unparseable: the CRS stays unknown
        crs = None
    if x.size == 0:
        raise MapFileError(f"{name}: the cloud has no points")
    raster = bin_points(x, y, z, cell)
    raster.metadata.update(source=name, reader="las", points=int(x.size),
                           point_format=int(las.header.point_format.id),
                           las_version=str(las.header.version))
    return Raster(raster.heights, raster.variance, raster.spacing, raster.origin, crs,
                  raster.metadata)


def bin_points(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64],
               cell: float) -> Raster:
    """Median height and MAD variance of the points in each ``cell`` x ``cell`` square.

    The grid starts at the cloud's smallest x and y: cell ``(iy, ix)`` holds the points with
    ``floor((x - xmin) / cell) = ix``, ``ceil(extent / cell)`` cells per axis (the last cell also
    takes the points on the far edge),
    its centre at ``xmin + (ix + 1/2) cell``.

    Statistic: the **median** of the heights in the cell. It is the value of a flat patch
    however the points spread across the cell, and up to half the returns may be outliers
    (multipath, birds, a few vegetation returns) before it moves far. On a slope it stays the
    height at the centre of the points, unbiased for a uniform spread; a low percentile would
    pick the ground under grass but biases bare ground by the noise and by the slope across the
    cell. Spread: ``(1.4826 * MAD)^2``, MAD the median absolute deviation from that median,
    which equals the variance of Gaussian noise and ignores the same outliers; it also holds
    the height change across the cell on a slope (``(slope * cell)^2 / 12``-ish). A cell with
    one point has variance 0, one without points NaN in both layers.

    Vectorised: one sort of (cell, z) for the medians, one of (cell, |z - median|) for the
    MADs, ``O(n log n)`` (about 0.3 s for 10^6 points, 4 s for 10^7).

    Parameters
    ----------
    x, y, z
        Point coordinates [m], 1-D, same length, at least one point.
    cell
        Cell size [m].

    Returns
    -------
    Raster
        ``metadata``: ``statistic``, ``variance``, ``cell``, ``counts`` (points per cell,
        ``(ny, nx)`` int array).
    """
    if not (isinstance(cell, int | float) and math.isfinite(cell) and cell > 0):
        raise InputError(f"cell must be a positive number of metres, got {cell!r}")
    x, y, z = (np.asarray(v, dtype=float).ravel() for v in (x, y, z))
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    x, y, z = x[keep], y[keep], z[keep]
    if x.size == 0:
        raise MapFileError("the cloud has no points")
    xmin, ymin = float(x.min()), float(y.min())
    nx = max(1, int(math.ceil((float(x.max()) - xmin) / cell)))
    ny = max(1, int(math.ceil((float(y.max()) - ymin) / cell)))
    ix = np.minimum(((x - xmin) / cell).astype(np.int64), nx - 1)
    iy = np.minimum(((y - ymin) / cell).astype(np.int64), ny - 1)
    flat = iy * nx + ix
    counts = np.bincount(flat, minlength=nx * ny)
    median = _sorted_medians(flat, z, counts)
    mad = _sorted_medians(flat, np.abs(z - median[flat]), counts)
    variance = (MAD_TO_SIGMA * mad) ** 2
    return Raster(
        heights=median.reshape(ny, nx), variance=variance.reshape(ny, nx),
        spacing=(float(cell), float(cell)), origin=(xmin + 0.5 * cell, ymin + 0.5 * cell),
        metadata={"statistic": "median", "variance": "(1.4826 MAD)^2", "cell": float(cell),
                  "counts": counts.reshape(ny, nx)},
    )


def _sorted_medians(flat: NDArray[np.int64], values: NDArray[np.float64],
                    counts: NDArray[np.int64]) -> NDArray[np.float64]:
    """Median of ``values`` per bin ``flat`` (NaN for empty bins), by one sort.

    The sort key is ``flat + (value - min) / span`` in ``[flat, flat + 1)``: one float argsort
    (several times faster than ``np.lexsort``); values closer than ``span * (n_bins + 1)``
    ulps may swap, which moves a median by less than that (sub-nanometre for metre spans).
    """
    lowest = float(values.min())
    span = float(values.max()) - lowest
    key = flat.astype(float)
    if span > 0:
        key += (values - lowest) * ((1.0 - 1e-9) / span)
    ordered = values[np.argsort(key)]
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    out = np.full(counts.size, np.nan)
    full = counts > 0
    s, n = starts[full], counts[full]
    out[full] = 0.5 * (ordered[s + (n - 1) // 2] + ordered[s + n // 2])
    return out
