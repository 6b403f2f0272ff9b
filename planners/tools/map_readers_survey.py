"""Field-map readers on the test sinusoid: ``python -m planners.tools.map_readers_survey``.

Writes ``z = 0.3 sin(0.5 x) + 0.3 cos(0.5 y)`` over ``--size`` x ``--size`` m into a temporary
folder in each format :mod:`mm_fac.world.readers` reads, reads it back and prints, per format,
the largest height error [m] against the analytic surface at the cell centres and the read
time [s] (best of ``--repeats``):

- **geotiff**: float32, ``--dem-cell`` m cells, north-up, EPSG:32633 with an offset origin;
- **las**, **laz**: ``--points`` uniform points with ``--noise`` m Gaussian noise, binned to
  ``--cloud-cell`` m cells (median; also the median of the MAD variance layer, against the
  noise's variance);
- **grid_map ros1**, **grid_map ros2**: the DEM grid as one ``grid_map_msgs/GridMap``
  (float32) with nonzero circular start indices, in a ROS 1 ``.bag`` and a ROS 2 bag.

For each format it then builds the :class:`~mm_fac.world.elevation_map.ElevationMap` of what
was read and compares, along ``--states`` states on a line through the map (the paper's base,
at rest and heading 30 deg, at least 1.5 m from the edges), the exact posture (z, roll, pitch)
and the normalised FAC (default ``lateral`` model) with those on the analytic
:class:`~mm_fac.world.terrain.Sinusoid`: the largest differences per format.

Needs the ``maps`` extra. Not a test: the numbers of the readers.
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mm_fac.world.readers import Raster, read_geotiff, read_grid_map, read_point_cloud
from mm_fac.world.readers.grid_map import write_grid_map_bag
from mm_fac.world.readers.raster import import_extra

WEST, SOUTH = 500_000.0, 5_000_000.0  # offset origin of the GeoTIFF [m], EPSG:32633


def surface(x: Any, y: Any) -> Any:
    """The test sinusoid [m]."""
    return 0.3 * np.sin(0.5 * x) + 0.3 * np.cos(0.5 * y)


def write_geotiff(path: Path, size: float, cell: float) -> None:
    """The sinusoid as a north-up float32 GeoTIFF, its south-west corner at (WEST, SOUTH)."""
    rasterio = import_extra("rasterio", "map_readers_survey")
    n = int(round(size / cell))
    north = SOUTH + n * cell
    cols, rows = np.meshgrid(np.arange(n), np.arange(n))
    data = surface(WEST + (cols + 0.5) * cell, north - (rows + 0.5) * cell).astype(np.float32)
    transform = rasterio.transform.Affine(cell, 0.0, WEST, 0.0, -cell, north)
    with rasterio.open(path, "w", driver="GTiff", width=n, height=n, count=1, dtype="float32",
                       crs="EPSG:32633", transform=transform) as dst:
        dst.write(data, 1)


def write_cloud(path: Path, size: float, points: int, noise: float, seed: int) -> None:
    """``points`` uniform points of the sinusoid plus Gaussian ``noise`` [m], 0.1 mm steps."""
    laspy = import_extra("laspy", "map_readers_survey")
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(0.0, size, points), rng.uniform(0.0, size, points)
    header = laspy.LasHeader(point_format=3, version="1.4")
    header.scales = np.array([1e-4, 1e-4, 1e-4])
    header.offsets = np.zeros(3)
    las = laspy.LasData(header)
    las.x, las.y, las.z = x, y, surface(x, y) + rng.normal(0.0, noise, points)
    las.write(str(path))


def _timed(read: Callable[[], Raster], repeats: int) -> tuple[Raster, float]:
    best, raster = float("inf"), None
    for _ in range(repeats):
        began = time.perf_counter()
        raster = read()
        best = min(best, time.perf_counter() - began)
    assert raster is not None
    return raster, best


def _row(name: str, raster: Raster, seconds: float, write_s: float) -> dict[str, Any]:
    error = np.abs(raster.heights - surface(raster.xs[None, :], raster.ys[:, None]))
    row = {"format": name, "shape": list(raster.shape), "cell": raster.spacing[0],
           "max_error_m": float(np.nanmax(error)), "unknown_cells": int(np.isnan(error).sum()),
           "read_s": seconds, "write_s": write_s}
    if raster.variance is not None and name in ("las", "laz"):
        row["median_variance_m2"] = float(np.nanmedian(raster.variance))
    return row


def against_the_surface(raster: Raster, size: float, states: int) -> dict[str, float]:
    """Largest posture and normalised-FAC differences, map against the analytic surface."""
    from mm_fac.motion import posture
    from mm_fac.motion.state import State
    from mm_fac.robot.model import load_robot
    from mm_fac.stability.map import stability_map
    from mm_fac.world.elevation_map import ElevationMap
    from mm_fac.world.terrain import Sinusoid

    ground = ElevationMap.from_raster(raster)
    exact = Sinusoid(0.3, 0.5, 0.3, 0.5)
    robot = load_robot("paper", with_arm=False, visuals=False)
    west = raster.origin[0] - 0.5 * raster.spacing[0]
    south = raster.origin[1] - 0.5 * raster.spacing[1]
    along = np.linspace(1.5, size - 1.5, states)
    x, y = west + along, south + 0.5 * size + 0.3 * (along - 0.5 * size)
    heading = np.radians(30.0)
    on_map = posture.exact(ground, robot.wheels, x, y, np.full(states, heading))
    on_surface = posture.exact(exact, robot.wheels, x, y, np.full(states, heading))
    fac = [[stability_map(robot, terrain, State(float(a), float(b), heading)).normalized_fac()
            for a, b in zip(x, y, strict=True)] for terrain in (ground, exact)]
    return {"states": states,
            "max_dz_m": float(np.max(np.abs(on_map.z - on_surface.z))),
            "max_droll_deg": float(np.degrees(np.max(np.abs(on_map.roll - on_surface.roll)))),
            "max_dpitch_deg": float(np.degrees(np.max(np.abs(on_map.pitch - on_surface.pitch)))),
            "max_dnormalized_fac": float(np.max(np.abs(np.subtract(*fac))))}


def survey(size: float, dem_cell: float, cloud_cell: float, points: int, noise: float,
           repeats: int, seed: int = 0, states: int = 12) -> list[dict[str, Any]]:
    """One row per format (module docstring)."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="mm_fac_maps_") as folder:
        root = Path(folder)
        began = time.perf_counter()
        write_geotiff(root / "dem.tif", size, dem_cell)
        write_s = time.perf_counter() - began
        dem, seconds = _timed(lambda: read_geotiff(root / "dem.tif"), repeats)
        rows.append(_row("geotiff", dem, seconds, write_s))
        rasters = [dem]
        for suffix in ("las", "laz"):
            path = root / f"cloud.{suffix}"
            began = time.perf_counter()
            write_cloud(path, size, points, noise, seed)
            write_s = time.perf_counter() - began
            cloud, seconds = _timed(lambda p=path: read_point_cloud(p, cloud_cell), repeats)
            rasters.append(cloud)
            row = _row(suffix, cloud, seconds, write_s)
            row["points"], row["noise_variance_m2"] = points, noise**2
            rows.append(row)
        heights = surface(dem.xs[None, :], dem.ys[:, None])
        start = (dem.shape[1] // 3, dem.shape[0] // 5)
        for ros in (1, 2):
            path = root / ("map.bag" if ros == 1 else "map_ros2")
            began = time.perf_counter()
            write_grid_map_bag(path, heights, dem_cell, dem.origin, np.full_like(heights, 1e-4),
                               ros=ros, start_index=start)
            write_s = time.perf_counter() - began
            grid, seconds = _timed(lambda p=path: read_grid_map(p), repeats)
            rasters.append(grid)
            row = _row(f"grid_map ros{ros}", grid, seconds, write_s)
            row["start_index"] = list(start)
            rows.append(row)
        for row, raster in zip(rows, rasters, strict=True):
            row.update(against_the_surface(raster, size, states))
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, int_at_least, positive_float

    parser = Parser(prog="python -m planners.tools.map_readers_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--size", type=positive_float("--size"), default=10.0,
                        help="side of the square map [m] (default 10)")
    parser.add_argument("--dem-cell", type=positive_float("--dem-cell"), default=0.05,
                        help="GeoTIFF and grid_map cell [m] (default 0.05)")
    parser.add_argument("--cloud-cell", type=positive_float("--cloud-cell"), default=0.1,
                        help="LAS/LAZ binning cell [m] (default 0.1)")
    parser.add_argument("--points", type=int_at_least("--points", 1), default=1_000_000,
                        help="points of the cloud (default 10^6)")
    parser.add_argument("--noise", type=positive_float("--noise", allow_zero=True),
                        default=0.01, help="standard deviation of the cloud's noise [m] "
                        "(default 0.01)")
    parser.add_argument("--repeats", type=int_at_least("--repeats", 1), default=3,
                        help="timed reads, the best kept (default 3)")
    parser.add_argument("--states", type=int_at_least("--states", 1), default=12,
                        help="states on the line of the posture and FAC comparison (default 12)")
    add_json(parser)
    args = parser.parse_args(argv)
    rows = survey(args.size, args.dem_cell, args.cloud_cell, args.points, args.noise,
                  args.repeats, states=args.states)
    if args.json:
        print(json.dumps({"formats": rows}))
        return 0
    print(f"sinusoid 0.3 sin(0.5 x) + 0.3 cos(0.5 y) over {args.size:g} m x {args.size:g} m")
    for r in rows:
        extra = (f", median variance {r['median_variance_m2']:.2e} m^2 (noise "
                 f"{r['noise_variance_m2']:.1e}), {r['points']} points"
                 if "median_variance_m2" in r else "")
        print(f"{r['format']:<14} {r['shape'][0]}x{r['shape'][1]} cells of {r['cell']:g} m: "
              f"max |z - z_exact| {r['max_error_m']:.2e} m, read {r['read_s']:.3f} s "
              f"(write {r['write_s']:.2f} s){extra}")
        print(f"{'':<14} {r['states']} states: max |dz| {r['max_dz_m']:.2e} m, |droll| "
              f"{r['max_droll_deg']:.2e} deg, |dpitch| {r['max_dpitch_deg']:.2e} deg, "
              f"|d normalised FAC| {r['max_dnormalized_fac']:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
