"""Survey DEMs as GeoTIFF (rasterio): :func:`read_geotiff`."""

from __future__ import annotations

import os

import numpy as np

from mm_fac.world.readers.raster import MapFileError, Raster, import_extra

__all__ = ["read_geotiff"]


def read_geotiff(path: str | os.PathLike[str], band: int = 1) -> Raster:
    """Read one band of a GeoTIFF DEM as a :class:`Raster` in the file's projected CRS.

    The affine transform must be axis-aligned (no rotation or shear); a north-up image
    (negative y step) is flipped so rows run along +y, and a negative x step is flipped too.
    The origin is the centre of the south-west cell. Nodata cells (and NaN) become NaN. The
    CRS must be projected in metres: a geographic CRS (degrees) or other linear units (feet)
    are refused; reproject first, e.g. ``gdalwarp -t_srs EPSG:326XX in.tif out.tif``. A file
    without a CRS is read as metres (``metadata["crs_assumed"]``).

    Parameters
    ----------
    path
        The ``.tif`` file.
    band
        1-based band index.

    Returns
    -------
    Raster
        No variance layer; ``metadata`` holds ``source``, ``reader``, ``band``, ``transform``
        (the file's 6 affine coefficients ``a, b, c, d, e, f``), ``nodata``, ``flipped``.

    Raises
    ------
    MapFileError
        Unreadable or corrupt file, missing band, rotated transform, CRS not in metres, no
        valid cell.
    MissingExtraError
        Without rasterio (extra ``maps``).
    """
    rasterio = import_extra("rasterio", "read_geotiff")
    name = os.fspath(path)
    try:
        with rasterio.open(name) as src:
            if not 1 <= band <= src.count:
                raise MapFileError(f"{name}: no band {band} (the file has {src.count})")
            transform, crs, nodata = src.transform, src.crs, src.nodata
            data = np.asarray(src.read(band), dtype=float)
    except rasterio.errors.RasterioError as error:
        raise MapFileError(f"{name}: not a readable GeoTIFF ({_reason(error)})") from None
    a, b, c, d, e, f = (float(v) for v in tuple(transform)[:6])
    if b != 0.0 or d != 0.0:
        raise MapFileError(
            f"{name}: rotated or sheared transform (b={b:.6g}, d={d:.6g}); resample it to a "
            "north-up grid first (gdalwarp)"
        )
    if a == 0.0 or e == 0.0:
        raise MapFileError(f"{name}: degenerate transform (a={a:.6g}, e={e:.6g})")
    crs_text, assumed = None, False
    if crs is None:
        assumed = True
    else:
        if crs.is_geographic:
            raise MapFileError(
                f"{name}: geographic CRS {crs.to_string()} in degrees; reproject it to a "
                "projected CRS in metres (e.g. UTM: gdalwarp -t_srs EPSG:326XX)"
            )
        unit, factor = crs.linear_units_factor
        if abs(float(factor) - 1.0) > 1e-12:
            raise MapFileError(
                f"{name}: CRS {crs.to_string()} in {unit} (x{factor:g} m), not metres; "
                "reproject it to a CRS in metres (gdalwarp -t_srs ...)"
            )
        crs_text = crs.to_string()
    if nodata is not None:
        data[data == nodata] = np.nan
    data[~np.isfinite(data)] = np.nan
    if np.isnan(data).all():
        raise MapFileError(f"{name}: every cell of band {band} is nodata")
    ny, nx = data.shape
    x0, dx = c + 0.5 * a, a
    y0, dy = f + 0.5 * e, e
    flipped = []
    if dy < 0:  # north-up: the first row is the north edge
        data, y0, dy = data[::-1], y0 + (ny - 1) * dy, -dy
        flipped.append("rows")
    if dx < 0:
        data, x0, dx = data[:, ::-1], x0 + (nx - 1) * dx, -dx
        flipped.append("columns")
    return Raster(
        heights=np.ascontiguousarray(data), variance=None, spacing=(dx, dy), origin=(x0, y0),
        crs=crs_text,
        metadata={"source": name, "reader": "geotiff", "band": band,
                  "transform": (a, b, c, d, e, f), "nodata": nodata, "flipped": flipped,
                  "crs_assumed": assumed},
    )


def _reason(error: BaseException) -> str:
    """The first line of what went wrong: GDAL's own message where rasterio defers to it.

    A truncated file's read fails with "Read failed. See previous exception for details.";
    the previous exception (GDAL's, e.g. "TIFFReadEncodedStrip() failed") is the reason, and
    it is said to be truncated or corrupt.
    """
    text = str(error)
    cause = error.__cause__ or error.__context__
    if "previous exception" in text and cause is not None:
        detail = str(cause).splitlines()[0] if str(cause) else type(cause).__name__
        return f"truncated or corrupt: {detail}"
    return text.splitlines()[0] if text else type(error).__name__
