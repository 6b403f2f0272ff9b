"""Field maps through the terrain spec: a GeoTIFF, a point cloud and a grid_map bag load as
ElevationMaps (dem:PATH), and the shipped jacksboro_dem scenario runs on its DEM written as a
GeoTIFF exactly as on the array it ships."""

from __future__ import annotations

import numpy as np
import pytest

import mm_fac
import planners
from mm_fac.errors import TerrainError
from mm_fac.world.readers.grid_map import write_grid_map_bag

rasterio = pytest.importorskip("rasterio")
laspy = pytest.importorskip("laspy")


def _write_geotiff(path, heights, cell, origin):
    """heights[iy, ix] at origin + (ix, iy) * cell (rows along +y) as a north-up GeoTIFF."""
    from rasterio.transform import Affine

    ny, nx = heights.shape
    west = origin[0] - 0.5 * cell
    north = origin[1] + (ny - 0.5) * cell
    with rasterio.open(path, "w", driver="GTiff", height=ny, width=nx, count=1,
                       dtype="float64", crs="EPSG:32633",
                       transform=Affine(cell, 0.0, west, 0.0, -cell, north)) as dataset:
        dataset.write(heights[::-1], 1)


def test_the_jacksboro_scenario_runs_through_the_geotiff_path(tmp_path):
    shipped = planners.load_scenario("jacksboro_dem")
    array_map = shipped.terrain()
    path = tmp_path / "jacksboro.tif"
    _write_geotiff(path, np.asarray(array_map.heights), 0.3, (0.0, 0.0))
    tif = mm_fac.parse_terrain(f"dem:{path}")
    assert tif.spec == f"dem:{path}" and tif.metadata["crs"] == "EPSG:32633"
    xs = np.random.default_rng(0).uniform(1.0, 10.0, (2, 50))
    np.testing.assert_allclose(tif.jet(*xs), array_map.jet(*xs), atol=1e-9)
    budget = {"max_expansions": 10, "time_limit": 600.0}
    from dataclasses import replace

    runs = [planners.run_plan(scenario.with_planner(**budget), "fac", "none", quiet=True)
            for scenario in (shipped, replace(shipped, terrain_spec=f"dem:{path}"))]
    assert runs[0].status == runs[1].status and runs[0].n_steps == runs[1].n_steps > 0
    np.testing.assert_allclose(runs[1].x, runs[0].x, atol=1e-6)
    assert runs[1].metadata["terrain"] == f"dem:{path}"


def test_a_point_cloud_and_a_grid_map_bag_load_by_their_spec(tmp_path):
    wave = mm_fac.Sinusoid(0.3, 0.5, 0.3, 0.5)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 4, 40000), rng.uniform(0, 3, 40000)
    z = wave.height(x, y) + rng.normal(0, 0.01, x.size)
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = [0.001, 0.001, 0.001]
    cloud = laspy.LasData(header)
    cloud.x, cloud.y, cloud.z = x, y, z
    cloud.write(tmp_path / "scan.las")
    scan = mm_fac.parse_terrain(f"dem:{tmp_path / 'scan.las'},cell=0.1")
    assert scan.spec.endswith("scan.las,cell=0.1") and scan.variance_layer is not None
    px, py = np.full(5, 2.0), np.linspace(1.0, 2.0, 5)
    np.testing.assert_allclose(scan.height(px, py), wave.height(px, py), atol=0.01)
    with pytest.raises(TerrainError, match="needs its cell size"):
        mm_fac.parse_terrain(f"dem:{tmp_path / 'scan.las'}")
    with pytest.raises(TerrainError, match="gives its own grid"):
        mm_fac.parse_terrain(f"dem:{tmp_path / 'scan.las'},cell=0.1,spacing=0.2")
    wave_heights = wave.height(*np.meshgrid(np.arange(0, 4, 0.05), np.arange(0, 3, 0.05)))
    for ros, name in ((1, "run.bag"), (2, "run2")):
        write_grid_map_bag(tmp_path / name, wave_heights, 0.05, start_index=(3, 5), ros=ros)
        bag = mm_fac.parse_terrain(f"dem:{tmp_path / name}")
        np.testing.assert_allclose(bag.height(px, py), wave.height(px, py), atol=1e-5)


def _flat_map_with_unknown(block: tuple[slice, slice]) -> mm_fac.ElevationMap:
    heights = np.zeros((80, 120))  # 12 m x 8 m at 0.1 m
    heights[block] = np.nan
    return mm_fac.ElevationMap(heights, 0.1, (0.0, 0.0))


def test_a_plan_goes_round_a_field_of_unknown_cells():
    """No state of the path stands on or interpolates across an unknown cell."""
    ground = _flat_map_with_unknown((slice(25, 55), slice(50, 70)))  # x 5-7 m, y 2.5-5.5 m
    robot = mm_fac.load_robot("paper", with_arm=False, visuals=False)
    config = planners.PlannerConfig(max_expansions=400, time_limit=600.0, first_solution=True)
    path = planners.plan(robot, ground, mm_fac.State(2.0, 4.0, 0.0), (10.0, 4.0), config)
    assert path.status == "reached"
    unknown = np.argwhere(~ground.known)
    centres = unknown[:, ::-1] * 0.1  # (x, y) of the unknown cells
    for k in range(path.n_states):
        pose = mm_fac.motion.posture.exact(ground, robot.wheels, path.x[k], path.y[k],
                                           path.heading[k])
        gaps = np.abs(pose.contacts[:, None, :2] - centres[None, :, :])
        # every contact at least the stencil's 6 cells from every unknown cell (on one axis)
        assert np.all(np.max(gaps, axis=-1) >= 0.55)


