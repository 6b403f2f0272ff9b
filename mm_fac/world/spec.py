"""Terrain specs: the one string form of a terrain (command line, scenario files, trajectories).

``flat``, ``plane:slope_deg=..,dir_deg=..``, ``sinusoid:A=..,a=..,B=..,b=..``,
``dem:PATH[,...]``, ``dem:jacksboro[,...]`` (angles in degrees); :func:`parse_terrain` reads
one, :attr:`~mm_fac.world.terrain.Terrain.spec` writes one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from mm_fac.errors import TerrainError
from mm_fac.world.elevation_map import JACKSBORO_DEFAULT_CELL, ElevationMap
from mm_fac.world.terrain import Plane, Sinusoid, Terrain

__all__ = ["parse_terrain", "spec_or_none"]

_SPEC_FORMS = (
    "'flat', 'plane:slope_deg=S[,dir_deg=D][,height=H]', 'sinusoid:A=..,a=..,B=..,b=..', "
    "'dem:PATH[,spacing=DX[;DY]][,zscale=K][,origin=X;Y][,fill=N]', "
    "'dem:MAP.tif', 'dem:SCAN.laz,cell=C', 'dem:RUN.bag[,topic=T]', "
    "'dem:jacksboro[,cell=C][,zscale=K][,rows=R0:R1][,cols=C0:C1]'"
)




def _spec_error(spec: str, problem: str) -> TerrainError:
    return TerrainError(f"bad terrain spec {spec!r}: {problem}; accepted forms: {_SPEC_FORMS}")


def _parse_fields(spec: str, body: str, allowed: Sequence[str]) -> dict[str, str]:
    """Split ``k=v,k=v`` into a dict, rejecting unknown, duplicate and malformed keys."""
    fields: dict[str, str] = {}
    for item in body.split(",") if body.strip() else []:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise _spec_error(spec, f"item {item!r} is not key=value")
        if key not in allowed:
            raise _spec_error(spec, f"unknown key {key!r} (allowed: {', '.join(allowed)})")
        if key in fields:
            raise _spec_error(spec, f"key {key!r} given twice")
        fields[key] = value
    return fields


def _float(spec: str, key: str, value: str) -> float:
    try:
        v = float(value)
    except ValueError:
        raise _spec_error(spec, f"{key}={value!r} is not a number") from None
    if not math.isfinite(v):
        raise _spec_error(spec, f"{key}={value!r} is not finite")
    return v


def _pair(spec: str, key: str, value: str) -> tuple[float, float]:
    parts = value.split(";")
    if len(parts) not in (1, 2):
        raise _spec_error(spec, f"{key}={value!r} must be one number or 'X;Y'")
    nums = [_float(spec, key, p) for p in parts]
    return (nums[0], nums[-1])


def _slice(spec: str, key: str, value: str) -> slice:
    lo, sep, hi = value.partition(":")
    try:
        if not sep:
            raise ValueError
        return slice(int(lo), int(hi))
    except ValueError:
        raise _spec_error(spec, f"{key}={value!r} is not START:STOP (integers)") from None


def spec_or_none(terrain: Terrain) -> str | None:
    """``terrain.spec``, or ``None`` for a terrain without one (an in-memory elevation map)."""
    try:
        return terrain.spec
    except TerrainError:
        return None


def parse_terrain(spec: str) -> Terrain:
    """Build a terrain from a spec string (the CLI/config surface; angles in degrees).

    Accepted forms::

        flat                                     Plane(0, 0)
        plane:slope_deg=10,dir_deg=30,height=0   Plane(radians(10), radians(30), 0)
        sinusoid:A=0.3,a=0.5,B=0.3,b=0.5         Sinusoid(0.3, 0.5, 0.3, 0.5)
        dem:PATH[,spacing=DX[;DY]][,zscale=K][,origin=X;Y][,fill=N]   ElevationMap.from_file
        dem:MAP.tif[,zscale=K][,fill=N]          a GeoTIFF (the maps extra)
        dem:SCAN.laz,cell=C[,zscale=K][,fill=N]  a LAS/LAZ point cloud binned to C [m] cells
        dem:RUN.bag[,topic=T][,fill=N]           grid_map messages of a ROS 1/2 bag
        dem:jacksboro[,cell=C][,zscale=K][,rows=R0:R1][,cols=C0:C1]  ElevationMap.from_jacksboro

    ``fill=N`` fills enclosed holes of at most ``N`` unknown cells
    (:meth:`ElevationMap.fill_holes`). ``PATH`` may not contain commas. Raises
    :class:`TerrainError` naming the spec, the bad key or value, and the accepted forms.
    """
    if not isinstance(spec, str):
        raise _spec_error(str(spec), f"expected a string, got {type(spec).__name__}")
    s = spec.strip()
    kind, _, body = s.partition(":")
    kind = kind.strip().lower()
    if kind == "flat":
        if body.strip():
            raise _spec_error(spec, "'flat' takes no parameters")
        return Plane(0.0, 0.0)
    if kind == "plane":
        f = _parse_fields(spec, body, ("slope_deg", "dir_deg", "height"))
        if "slope_deg" not in f:
            raise _spec_error(spec, "missing key 'slope_deg'")
        slope = _float(spec, "slope_deg", f["slope_deg"])
        if abs(slope) >= 90:
            raise _spec_error(spec, f"slope_deg={slope:g} is not in (-90, 90)")
        return Plane(
            math.radians(slope),
            math.radians(_float(spec, "dir_deg", f.get("dir_deg", "0"))),
            _float(spec, "height", f.get("height", "0")),
        )
    if kind == "sinusoid":
        keys = ("A", "a", "B", "b")
        f = _parse_fields(spec, body, keys)
        missing = [k for k in keys if k not in f]
        if missing:
            raise _spec_error(spec, f"missing key(s) {', '.join(repr(k) for k in missing)}")
        return Sinusoid(*(_float(spec, k, f[k]) for k in keys))
    if kind == "dem":
        path, _, rest = body.partition(",")
        path = path.strip()
        if not path or "=" in path:
            raise _spec_error(spec, "dem needs a PATH or 'jacksboro' before any key=value")
        if path.lower() == "jacksboro":
            f = _parse_fields(spec, rest, ("cell", "zscale", "rows", "cols"))
            cell = _float(spec, "cell", f.get("cell", repr(JACKSBORO_DEFAULT_CELL)))
            if cell <= 0:
                raise _spec_error(spec, f"cell={cell:g} must be positive")
            zscale = _float(spec, "zscale", f["zscale"]) if "zscale" in f else None
            if zscale is not None and zscale <= 0:
                raise _spec_error(spec, f"zscale={zscale:g} must be positive")
            crop = None
            if "rows" in f or "cols" in f:
                crop = (
                    _slice(spec, "rows", f["rows"]) if "rows" in f else slice(None),
                    _slice(spec, "cols", f["cols"]) if "cols" in f else slice(None),
                )
            return ElevationMap.from_jacksboro(cell, zscale, crop)
        f = _parse_fields(spec, rest, ("spacing", "zscale", "origin", "fill", "cell", "topic"))
        spacing = _pair(spec, "spacing", f["spacing"]) if "spacing" in f else None
        origin = _pair(spec, "origin", f["origin"]) if "origin" in f else None
        zscale = _float(spec, "zscale", f.get("zscale", "1"))
        fill = None
        if "fill" in f:
            if not f["fill"].isdigit():
                raise _spec_error(spec, f"fill={f['fill']!r} is not a cell count (integer >= 0)")
            fill = int(f["fill"])
        cell = _float(spec, "cell", f["cell"]) if "cell" in f else None
        return ElevationMap.from_file(path, spacing=spacing, zscale=zscale, origin=origin,
                                      fill=fill, cell=cell, topic=f.get("topic"))
    raise _spec_error(spec, f"unknown terrain kind {kind!r}")
