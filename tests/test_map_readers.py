"""Map readers (mm_fac.world.readers): GeoTIFF, LAS/LAZ, grid_map bags; every file in tmp_path."""

import numpy as np
import pytest

pytest.importorskip("rasterio")
pytest.importorskip("laspy")
pytest.importorskip("rosbags")

from mm_fac.errors import MissingExtraError, TerrainError  # noqa: E402
from mm_fac.world.readers import (  # noqa: E402
    MapFileError,
    Raster,
    read_geotiff,
    read_grid_map,
    read_point_cloud,
)
from mm_fac.world.readers.grid_map import grid_map_typestore, write_grid_map_bag  # noqa: E402

WEST, NORTH = 500_010.0, 5_000_020.0  # offset origin in EPSG:32633 [m]


def surface(x, y):
    return 0.3 * np.sin(0.5 * x) + 0.3 * np.cos(0.5 * y)


def write_tif(path, nx=80, ny=60, cell=0.05, crs="EPSG:32633", transform=None, data=None,
              nodata=None):
    import rasterio
    from rasterio.transform import Affine

    transform = transform or Affine(cell, 0.0, WEST, 0.0, -cell, NORTH)  # north-up
    if data is None:
        cols, rows = np.meshgrid(np.arange(nx), np.arange(ny))
        x, y = WEST + (cols + 0.5) * cell, NORTH - (rows + 0.5) * cell
        data = surface(x, y).astype(np.float32)
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0],
                       count=1, dtype=data.dtype, crs=crs, transform=transform,
                       nodata=nodata) as dst:
        dst.write(data, 1)
    return path


def write_las(path, x, y, z, point_format=3):
    import laspy

    header = laspy.LasHeader(point_format=point_format, version="1.4")
    header.scales = np.array([0.001, 0.001, 0.0001])
    header.offsets = np.array([np.floor(x.min()) if x.size else 0.0,
                               np.floor(y.min()) if y.size else 0.0, 0.0])
    las = laspy.LasData(header)
    las.x, las.y, las.z = x, y, z
    las.write(str(path))
    return path


def noisy_cloud(n=60_000, seed=0):
    rng = np.random.default_rng(seed)
    x = 300.0 + rng.uniform(0.0, 2.0, n)
    y = -40.0 + rng.uniform(0.0, 1.5, n)
    return x, y, surface(x, y) + rng.normal(0.0, 0.01, n)


def test_geotiff_reads_the_analytic_heights_east_and_north(tmp_path):
    raster = read_geotiff(write_tif(tmp_path / "dem.tif"))
    assert isinstance(raster, Raster) and raster.shape == (60, 80) and raster.variance is None
    assert raster.spacing == pytest.approx((0.05, 0.05))
    # origin = the south-west cell's centre; rows run north (+y), columns east (+x)
    assert raster.origin == pytest.approx((WEST + 0.025, NORTH - 60 * 0.05 + 0.025))
    expected = surface(raster.xs[None, :], raster.ys[:, None])
    assert np.max(np.abs(raster.heights - expected)) < 2e-7 * 4
    assert raster.heights[0, 0] == pytest.approx(surface(WEST + 0.025, NORTH - 2.975), abs=1e-6)
    assert raster.crs == "EPSG:32633" and raster.metadata["flipped"] == ["rows"]
    assert raster.metadata["reader"] == "geotiff" and raster.metadata["transform"][0] == 0.05


def test_geotiff_nodata_cells_are_unknown(tmp_path):
    data = np.ones((8, 10), np.float32)
    data[0, 0] = -9999.0  # the north-west cell: after the flip, the last row's first cell
    raster = read_geotiff(write_tif(tmp_path / "nd.tif", data=data, nodata=-9999.0))
    assert np.isnan(raster.heights[-1, 0]) and np.isnan(raster.heights).sum() == 1
    assert raster.metadata["nodata"] == -9999.0


def test_point_cloud_median_and_variance(tmp_path):
    x, y, z = noisy_cloud()
    for suffix in ("las", "laz"):
        raster = read_point_cloud(write_las(tmp_path / f"cloud.{suffix}", x, y, z), 0.1)
        assert raster.shape == (15, 20) and raster.spacing == (0.1, 0.1)
        assert raster.origin == pytest.approx((x.min() + 0.05, y.min() + 0.05), abs=1e-3)
        expected = surface(raster.xs[None, :], raster.ys[:, None])
        assert np.max(np.abs(raster.heights - expected)) < 0.005
        assert 0.6e-4 < np.median(raster.variance) < 2e-4
        assert raster.metadata["statistic"] == "median" and raster.metadata["points"] == x.size


def test_point_cloud_empty_cells_are_unknown(tmp_path):
    x = np.array([0.0, 0.05, 0.95, 0.93])
    y = np.array([0.0, 0.02, 0.0, 0.01])
    z = np.array([1.0, 3.0, 2.0, 2.0])
    raster = read_point_cloud(write_las(tmp_path / "c.las", x, y, z), 0.1)
    assert raster.shape == (1, 10)
    assert raster.heights[0, 0] == pytest.approx(2.0) and raster.heights[0, 9] == 2.0
    assert np.isnan(raster.heights[0, 1:9]).all() and np.isnan(raster.variance[0, 1:9]).all()
    assert raster.metadata["counts"][0].tolist() == [2, 0, 0, 0, 0, 0, 0, 0, 0, 2]


def test_bin_points_medians_and_mads_equal_numpy_per_cell():
    from mm_fac.world.readers.point_cloud import MAD_TO_SIGMA, bin_points

    rng = np.random.default_rng(3)
    x, y, z = rng.uniform(0, 1, 3000), rng.uniform(0, 0.7, 3000), rng.normal(0, 1, 3000)
    raster = bin_points(x, y, z, 0.25)
    assert raster.shape == (3, 4)
    ix = np.minimum(((x - x.min()) / 0.25).astype(int), 3)
    iy = np.minimum(((y - y.min()) / 0.25).astype(int), 2)
    for b in range(3):
        for a in range(4):
            zs = z[(ix == a) & (iy == b)]
            median = np.median(zs)
            assert raster.heights[b, a] == median
            assert raster.variance[b, a] == pytest.approx(
                (MAD_TO_SIGMA * np.median(np.abs(zs - median))) ** 2, rel=1e-12)


@pytest.mark.parametrize("ros", [1, 2])
def test_grid_map_axes_pinned_by_hand(tmp_path, ros):
    """A GridMap built in grid_map's own terms, not by the reader's inverse.

    Buffer cell (r, c) of M (size_x rows, size_y columns, column-major: flat c * size_x + r)
    holds the unwrapped index i = (r - outer) mod size_x, j = (c - inner) mod size_y, whose
    centre is position + length / 2 - (index + 1/2) * resolution.
    """
    store = grid_map_typestore(ros)
    t = store.types
    res, nx, ny, outer, inner = 0.5, 4, 3, 1, 2
    px, py = 10.0, -5.0
    flat = np.empty(nx * ny, np.float32)
    for r in range(nx):
        for c in range(ny):
            i, j = (r - outer) % nx, (c - inner) % ny
            x = px + nx * res / 2 - (i + 0.5) * res
            y = py + ny * res / 2 - (j + 0.5) * res
            flat[c * nx + r] = 100 * x + y
    dims = [t["std_msgs/msg/MultiArrayDimension"](label="column_index", size=ny,
                                                  stride=nx * ny),
            t["std_msgs/msg/MultiArrayDimension"](label="row_index", size=nx, stride=nx)]
    array = t["std_msgs/msg/Float32MultiArray"](
        layout=t["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0), data=flat)
    stamp = t["builtin_interfaces/msg/Time"](sec=3, nanosec=0)
    header = (t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="odom") if ros == 1
              else t["std_msgs/msg/Header"](stamp=stamp, frame_id="odom"))
    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=px, y=py, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    info_fields = dict(resolution=res, length_x=nx * res, length_y=ny * res, pose=pose)
    info = t["grid_map_msgs/msg/GridMapInfo"](**({"header": header} if ros == 1 else {}),
                                              **info_fields)
    body = dict(info=info, layers=["elevation"], basic_layers=[], data=[array],
                outer_start_index=outer, inner_start_index=inner)
    msg = t["grid_map_msgs/msg/GridMap"](**({} if ros == 1 else {"header": header}), **body)
    path = tmp_path / ("map.bag" if ros == 1 else "map")
    if ros == 1:
        from rosbags.rosbag1 import Writer

        with Writer(path) as writer:
            conn = writer.add_connection("/map", "grid_map_msgs/msg/GridMap", typestore=store)
            writer.write(conn, 3 * 10**9, store.serialize_ros1(msg, "grid_map_msgs/msg/GridMap"))
    else:
        from rosbags.rosbag2 import Writer

        with Writer(path, version=8) as writer:
            conn = writer.add_connection("/map", "grid_map_msgs/msg/GridMap", typestore=store)
            writer.write(conn, 3 * 10**9, store.serialize_cdr(msg, "grid_map_msgs/msg/GridMap"))
    raster = read_grid_map(path)
    assert raster.shape == (ny, nx) and raster.variance is None and raster.crs == "odom"
    assert raster.origin == pytest.approx((px - 1.0 + 0.25, py - 0.75 + 0.25))
    expected = 100 * raster.xs[None, :] + raster.ys[:, None]
    np.testing.assert_allclose(raster.heights, expected, atol=1e-3)
    assert raster.metadata["start_index"] == (outer, inner) and raster.metadata["stamp"] == 3.0


@pytest.mark.parametrize("ros", [1, 2])
def test_grid_map_round_trip_of_the_sinusoid(tmp_path, ros):
    xs, ys = 2.0 + 0.1 * np.arange(30), -1.0 + 0.1 * np.arange(20)
    heights = surface(xs[None, :], ys[:, None])
    variance = np.full_like(heights, 1e-4)
    variance[3, 4] = np.nan
    path = tmp_path / ("m.bag" if ros == 1 else "m")
    write_grid_map_bag(path, heights, 0.1, (2.0, -1.0), variance, ros=ros,
                       start_index=(7, 13), stamps=(1.0, 2.0, 5.0))
    last = read_grid_map(path)
    assert last.metadata["time"] == pytest.approx(5.0)
    assert last.origin == pytest.approx((2.0, -1.0)) and last.spacing == (0.1, 0.1)
    assert np.max(np.abs(last.heights - heights)) < 1e-6
    assert np.isnan(last.variance[3, 4]) and np.nanmax(last.variance) == pytest.approx(1e-4)
    nearest = read_grid_map(path, time=1.8, layers=("elevation",))
    assert nearest.metadata["time"] == pytest.approx(2.0) and nearest.variance is None


def _truncated(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    return path


def _bag_with(tmp_path, topic_type):
    from rosbags.rosbag2 import Writer

    store = grid_map_typestore(2)
    path = tmp_path / "other"
    with Writer(path, version=8) as writer:
        if topic_type == "string":
            conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
            writer.write(conn, 1, store.serialize_cdr(store.types["std_msgs/msg/String"](
                data="hi"), "std_msgs/msg/String"))
    return path


BAD = {
    "tif truncated": (lambda p: read_geotiff(_truncated(write_tif(p / "t.tif"))),
                      "not a readable GeoTIFF"),
    "tif corrupt": (lambda p: (p / "c.tif").write_bytes(b"II*\x00garbage" * 10)
                    and read_geotiff(p / "c.tif"), "not a readable GeoTIFF"),
    "tif missing": (lambda p: read_geotiff(p / "none.tif"), "not a readable GeoTIFF"),
    "tif degrees": (lambda p: read_geotiff(write_tif(p / "g.tif", crs="EPSG:4326")),
                    "geographic CRS EPSG:4326 in degrees; reproject"),
    "tif feet": (lambda p: read_geotiff(write_tif(p / "f.tif", crs="EPSG:2227")),
                 "not metres; reproject"),
    "tif all nodata": (lambda p: read_geotiff(write_tif(
        p / "n.tif", data=np.full((6, 6), -1.0, np.float32), nodata=-1.0)), "every cell"),
    "tif rotated": (lambda p: read_geotiff(write_tif(p / "r.tif", transform=__import__(
        "rasterio.transform").transform.Affine(0.05, 0.01, WEST, 0.01, -0.05, NORTH))),
                    "rotated or sheared transform"),
    "tif band": (lambda p: read_geotiff(write_tif(p / "b.tif"), band=2), "no band 2"),
    "las no points": (lambda p: read_point_cloud(write_las(
        p / "e.las", np.zeros(0), np.zeros(0), np.zeros(0)), 0.1), "the cloud has no points"),
    "las truncated": (lambda p: read_point_cloud(_truncated(write_las(
        p / "t.las", *noisy_cloud(2000))), 0.1), "not a readable LAS/LAZ file"),
    "laz truncated": (lambda p: read_point_cloud(_truncated(write_las(
        p / "t.laz", *noisy_cloud(2000))), 0.1), "not a readable LAS/LAZ file"),
    "las corrupt": (lambda p: (p / "c.las").write_bytes(b"LASF" + b"\x00" * 50)
                    and read_point_cloud(p / "c.las", 0.1), "not a readable LAS/LAZ file"),
    "bag without topic": (lambda p: read_grid_map(_bag_with(p, "string")),
                          "no grid_map_msgs/GridMap topic (topics: /chatter)"),
    "bag unknown topic": (lambda p: read_grid_map(_bag_with(p, "string"), topic="/map"),
                          "no GridMap topic '/map' (GridMap topics: none)"),
    "bag corrupt": (lambda p: (p / "c.bag").write_bytes(b"#ROSBAG V2.0\n" + b"\x01" * 40)
                    and read_grid_map(p / "c.bag"), "not a readable ROS bag"),
    "bag missing": (lambda p: read_grid_map(p / "none.bag"), "no such bag"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_give_one_line_errors(tmp_path, case):
    call, message = BAD[case]
    with pytest.raises(MapFileError) as error:
        call(tmp_path)
    assert isinstance(error.value, TerrainError)
    text = str(error.value)
    assert message in text and "\n" not in text


def test_missing_extra_names_the_maps_extra(monkeypatch):
    import sys

    for name, call in (("rasterio", lambda: read_geotiff("x.tif")),
                       ("laspy", lambda: read_point_cloud("x.las", 0.1)),
                       ("rosbags.highlevel", lambda: read_grid_map("x.bag"))):
        monkeypatch.setitem(sys.modules, name, None)  # import of NAME halted: as if absent
        with pytest.raises(MissingExtraError, match=r"needs the optional extra \[maps\]"):
            call()
