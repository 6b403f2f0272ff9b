"""Tests of mm_fac.world.terrain: analytic values, finite-difference jets, specs and errors."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import OutOfMapError, TerrainError
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import JET_ORDER, Plane, Sinusoid, Terrain

# For each jet component of order >= 1: (index of the lower-order component, axis of the
# derivative). Mixed ones are checked along both possible paths.
FD_PATHS = {
    "gx": [("g", "x")],
    "gy": [("g", "y")],
    "gxx": [("gx", "x")],
    "gxy": [("gx", "y"), ("gy", "x")],
    "gyy": [("gy", "y")],
    "gxxx": [("gxx", "x")],
    "gxxy": [("gxx", "y"), ("gxy", "x")],
    "gxyy": [("gxy", "y"), ("gyy", "x")],
    "gyyy": [("gyy", "y")],
}
IDX = {name: k for k, name in enumerate(JET_ORDER)}


def sampled_sinusoid(x, y):
    return 0.3 * np.sin(0.5 * x) + 0.2 * np.cos(0.7 * y) + 0.05 * x * y / 10


@functools.cache
def synthetic_map() -> ElevationMap:
    """Smooth analytic surface sampled on a 0.25 m grid over [-2, 8] x [1, 9] m."""
    xs = -2.0 + 0.25 * np.arange(41)
    ys = 1.0 + 0.25 * np.arange(33)
    X, Y = np.meshgrid(xs, ys)  # rows = y
    return ElevationMap(sampled_sinusoid(X, Y), 0.25, (-2.0, 1.0))


@functools.cache
def jacksboro_crop() -> ElevationMap:
    return parse_terrain("dem:jacksboro,rows=100:160,cols=200:270")  # type: ignore[return-value]


@functools.cache
def jacksboro_full() -> ElevationMap:
    return parse_terrain("dem:jacksboro")  # type: ignore[return-value]


def check_jet_fd(terrain: Terrain, x: float, y: float, h: float, rtol: float, atol: float):
    """Every jet component against a central difference of the lower-order component."""
    shifts = {"x": np.array([[h, 0.0], [-h, 0.0]]), "y": np.array([[0.0, h], [0.0, -h]])}
    j0 = terrain.jet(x, y)
    for name, paths in FD_PATHS.items():
        for lower, axis in paths:
            d = shifts[axis]
            jp = terrain.jet(x + d[:, 0], y + d[:, 1])
            fd = (jp[0, IDX[lower]] - jp[1, IDX[lower]]) / (2 * h)
            assert j0[IDX[name]] == pytest.approx(fd, rel=rtol, abs=atol), (name, lower, axis)


# ---------------------------------------------------------------------- jets vs finite differences
coord = st.floats(-20.0, 20.0, allow_nan=False)


@given(
    x=coord,
    y=coord,
    slope_deg=st.floats(-80.0, 80.0),
    dir_deg=st.floats(-360.0, 360.0),
    z0=st.floats(-5.0, 5.0),
)
def test_plane_jet_matches_finite_differences(x, y, slope_deg, dir_deg, z0):
    plane = Plane(math.radians(slope_deg), math.radians(dir_deg), z0)
    check_jet_fd(plane, x, y, h=1e-3, rtol=1e-6, atol=1e-6)


@given(
    x=coord,
    y=coord,
    A=st.floats(-1.0, 1.0),
    a=st.floats(-2.0, 2.0),
    B=st.floats(-1.0, 1.0),
    b=st.floats(-2.0, 2.0),
)
def test_sinusoid_jet_matches_finite_differences(x, y, A, a, B, b):
    # truncation error h^2/6 * |A| |a|^5 <= 1e-8 * 32/6; round-off ~ 1e-16 * 8 / h
    check_jet_fd(Sinusoid(A, a, B, b), x, y, h=1e-4, rtol=1e-6, atol=1e-6)


@settings(deadline=None, max_examples=60)
@given(x=st.floats(-1.9, 7.9), y=st.floats(1.1, 8.9))
def test_elevation_map_jet_matches_finite_differences(x, y):
    check_jet_fd(synthetic_map(), x, y, h=1e-4, rtol=1e-5, atol=1e-5)


@settings(deadline=None, max_examples=40)
@given(u=st.floats(0.01, 0.99), v=st.floats(0.01, 0.99))
def test_jacksboro_jet_matches_finite_differences(u, v):
    m = jacksboro_crop()
    xmin, xmax, ymin, ymax = m.bounds
    x, y = xmin + u * (xmax - xmin), ymin + v * (ymax - ymin)
    # third derivatives reach ~1e3 1/m^2 on the real DEM at 0.1 m cells: scale the tolerance
    check_jet_fd(m, x, y, h=1e-5, rtol=1e-4, atol=1e-3)


# ---------------------------------------------------------------------- Plane
@given(
    slope_deg=st.floats(-85.0, 85.0),
    dir_deg=st.floats(-180.0, 180.0),
    x=coord,
    y=coord,
    dist=st.floats(-10.0, 10.0),
)
def test_plane_rises_along_direction_and_is_level_across(slope_deg, dir_deg, x, y, dist):
    s, d = math.radians(slope_deg), math.radians(dir_deg)
    p = Plane(s, d, 0.5)
    z0 = p.height(x, y)
    along = p.height(x + dist * math.cos(d), y + dist * math.sin(d))
    across = p.height(x - dist * math.sin(d), y + dist * math.cos(d))
    assert along - z0 == pytest.approx(math.tan(s) * dist, rel=1e-9, abs=1e-9)
    assert across - z0 == pytest.approx(0.0, abs=1e-9 * (1 + abs(math.tan(s)) * 30))


@given(slope_deg=st.floats(-85.0, 85.0), dir_deg=st.floats(-180.0, 180.0))
def test_plane_normal_tilt_equals_slope_and_points_downhill(slope_deg, dir_deg):
    s, d = math.radians(slope_deg), math.radians(dir_deg)
    n = Plane(s, d).normal(np.array([0.0, 3.0]), np.array([1.0, -2.0]))
    assert n.shape == (2, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, rtol=1e-12)
    assert np.all(n[:, 2] > 0)
    np.testing.assert_allclose(np.arccos(n[:, 2]), abs(s), atol=1e-7)
    # the horizontal part of the normal points downhill, i.e. along -direction * sign(slope)
    horiz = n[0, :2] @ np.array([math.cos(d), math.sin(d)])
    assert horiz == pytest.approx(-math.sin(s), abs=1e-12)


def test_flat_is_zero_plane():
    flat = parse_terrain("flat")
    assert flat == Plane(0.0, 0.0)
    np.testing.assert_array_equal(flat.jet([1.0, -3.0], 2.0), np.zeros((2, 10)))
    np.testing.assert_array_equal(flat.normal(0.0, 0.0), [0.0, 0.0, 1.0])
    assert flat.bounds is None


# ---------------------------------------------------------------------- Sinusoid
def test_sinusoid_closed_form_values():
    t = Sinusoid(0.3, 0.5, 0.2, 2.0)
    # x = pi: sin(pi/2) = 1, y = 0: cos(0) = 1
    j = t.jet(math.pi, 0.0)
    expected = [0.5, 0.0, 0.0, -0.3 * 0.25, 0.0, -0.2 * 4.0, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(j, expected, atol=1e-15)
    # x = 0, y = pi/4: sin 0 = 0, cos(pi/2) = 0, sin(pi/2) = 1
    j = t.jet(0.0, math.pi / 4)
    expected = [0.0, 0.15, -0.4, 0.0, 0.0, 0.0, -0.3 * 0.125, 0.0, 0.0, 0.2 * 8.0]
    np.testing.assert_allclose(j, expected, atol=1e-15)
    assert t.height(1.0, 2.0) == pytest.approx(0.3 * math.sin(0.5) + 0.2 * math.cos(4.0))
    # normal at (0, 0): gradient (0.15, 0)
    np.testing.assert_allclose(
        t.normal(0.0, 0.0), np.array([-0.15, 0.0, 1.0]) / math.hypot(1, 0.15)
    )


def test_shapes_broadcast_and_hessian_symmetric():
    t = Sinusoid(0.3, 0.5, 0.3, 0.5)
    x = np.linspace(0, 1, 3)[:, None]
    y = np.linspace(0, 1, 4)[None, :]
    assert t.jet(x, y).shape == (3, 4, 10)
    assert t.height(x, y).shape == (3, 4)
    assert t.gradient(x, y).shape == (3, 4, 2)
    assert t.normal(x, y).shape == (3, 4, 3)
    hess = t.hessian(x, y)
    assert hess.shape == (3, 4, 2, 2)
    np.testing.assert_array_equal(hess, np.swapaxes(hess, -1, -2))
    assert t.jet(1.0, 2.0).shape == (10,)
    m = synthetic_map()
    assert m.jet(x, y + 2).shape == (3, 4, 10)
    np.testing.assert_allclose(m.hessian(1.0, 2.0)[0, 1], m.jet(1.0, 2.0)[4])


# ---------------------------------------------------------------------- ElevationMap
def test_elevation_map_interpolates_nodes_exactly():
    rng = np.random.default_rng(0)
    heights = rng.normal(size=(9, 12))
    m = ElevationMap(heights, (0.5, 0.3), (1.0, -2.0))
    iy, ix = np.meshgrid(np.arange(9), np.arange(12), indexing="ij")
    z = m.height(1.0 + 0.5 * ix, -2.0 + 0.3 * iy)
    np.testing.assert_allclose(z, heights, atol=1e-9)
    assert m.bounds == pytest.approx((1.0, 6.5, -2.0, 0.4))


def test_elevation_map_reproduces_quadratic_exactly():
    def quad(x, y):
        return 0.1 * x**2 - 0.05 * x * y + 0.2 * y**2 + 0.3 * x - y + 2

    xs, ys = 0.4 * np.arange(10), 0.5 * np.arange(8)
    X, Y = np.meshgrid(xs, ys)
    m = ElevationMap(quad(X, Y), (0.4, 0.5))
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, xs[-1], 200), rng.uniform(0, ys[-1], 200)
    j = m.jet(x, y)
    np.testing.assert_allclose(j[:, 0], quad(x, y), atol=1e-9)
    np.testing.assert_allclose(j[:, 1], 0.2 * x - 0.05 * y + 0.3, atol=1e-8)
    np.testing.assert_allclose(j[:, 2], -0.05 * x + 0.4 * y - 1, atol=1e-8)
    np.testing.assert_allclose(j[:, 3:6], np.tile([0.2, -0.05, 0.4], (200, 1)), atol=1e-7)
    np.testing.assert_allclose(j[:, 6:], 0.0, atol=1e-5)


def test_elevation_map_reproduces_sampled_sinusoid_between_nodes():
    m = synthetic_map()
    rng = np.random.default_rng(2)
    x, y = rng.uniform(-2, 8, 500), rng.uniform(1, 9, 500)
    np.testing.assert_allclose(m.height(x, y), sampled_sinusoid(x, y), atol=1e-5)
    exact = Sinusoid(0.3, 0.5, 0.2, 0.7).gradient(x, y) + 0.005 * np.stack([y, x], axis=-1)
    np.testing.assert_allclose(m.gradient(x, y), exact, atol=1e-3)


def test_jacksboro_default_shape_extent_and_true_slope_scale():
    m = jacksboro_full()
    assert m.shape == (344, 403)
    assert m.spacing == (0.1, 0.1)
    np.testing.assert_allclose(m.bounds, (0.0, 40.2, 0.0, 34.3), atol=1e-9)
    assert m.heights.min() == 0.0
    # real relief 1076 - 236 = 840 m over 83.03 m cells -> 840 * 0.1 / 83.03 m
    assert m.heights.max() == pytest.approx(840 * 0.1 / 83.03, rel=1e-3)
    # row 0 is the south edge: the file's last row
    from matplotlib import cbook

    with cbook.get_sample_data("jacksboro_fault_dem.npz") as d:
        raw = np.asarray(d["elevation"], dtype=float)
    np.testing.assert_allclose(m.heights[0], (raw[-1] - raw.min()) * 0.1 / 83.0312, rtol=1e-5)
    # real slopes: steepest east-west cell step 38.5 deg (47 deg north-south), any cell size
    step = np.abs(np.diff(m.heights, axis=1)).max() / 0.1
    assert math.degrees(math.atan(step)) == pytest.approx(38.5, abs=0.5)  # east-west step
    small = parse_terrain("dem:jacksboro,cell=0.05")
    assert np.abs(np.diff(small.heights, axis=1)).max() / 0.05 == pytest.approx(step, rel=1e-9)


def test_jacksboro_options():
    m = ElevationMap.from_jacksboro(
        cell_size=0.2, vertical_scale=0.01, crop=(slice(0, 20), slice(5, 35))
    )
    assert m.shape == (20, 30)
    np.testing.assert_allclose(m.bounds, (0.0, 5.8, 0.0, 3.8), atol=1e-12)
    assert m.spec == "dem:jacksboro,cell=0.2,zscale=0.01,rows=0:20,cols=5:35"
    assert parse_terrain(m.spec) == m


# ---------------------------------------------------------------------- spec round trip
def assert_same_heights(a: Terrain, b: Terrain, x, y):
    np.testing.assert_allclose(a.height(x, y), b.height(x, y), rtol=1e-10, atol=1e-10)


@given(
    slope_deg=st.floats(-89.0, 89.0),
    dir_deg=st.floats(-720.0, 720.0),
    z0=st.floats(-100.0, 100.0),
    x=coord,
    y=coord,
)
def test_plane_spec_round_trip(slope_deg, dir_deg, z0, x, y):
    p = Plane(math.radians(slope_deg), math.radians(dir_deg), z0)
    q = parse_terrain(p.spec)
    assert isinstance(q, Plane)
    assert q == p and hash(q) == hash(p)
    assert q.spec == p.spec
    np.testing.assert_allclose(q.height(x, y), p.height(x, y), rtol=1e-9, atol=1e-9)


@given(
    A=st.floats(-2.0, 2.0),
    a=st.floats(-3.0, 3.0),
    B=st.floats(-2.0, 2.0),
    b=st.floats(-3.0, 3.0),
    x=coord,
    y=coord,
)
def test_sinusoid_spec_round_trip(A, a, B, b, x, y):
    s = Sinusoid(A, a, B, b)
    q = parse_terrain(s.spec)
    assert q == s and q.spec == s.spec
    np.testing.assert_allclose(q.height(x, y), s.height(x, y), rtol=1e-9, atol=1e-9)


def test_spec_strings_from_the_brief():
    p = parse_terrain("plane:slope_deg=10,dir_deg=30")
    assert p == Plane(math.radians(10), math.radians(30))
    assert p.height(math.cos(math.radians(30)), math.sin(math.radians(30))) == pytest.approx(
        math.tan(math.radians(10))
    )
    assert parse_terrain("sinusoid:A=0.3,a=0.5,B=0.3,b=0.5") == Sinusoid(0.3, 0.5, 0.3, 0.5)
    assert "Plane" in repr(p) and "slope_deg=10" in repr(p)
    assert p != Sinusoid(0.3, 0.5, 0.3, 0.5)


def test_dem_file_spec_round_trip(tmp_path):
    m = synthetic_map()
    npz = tmp_path / "map.npz"
    np.savez(npz, heights=m.heights, spacing=np.array(m.spacing), origin=np.array(m.origin))
    loaded = parse_terrain(f"dem:{npz}")
    assert loaded == m
    again = parse_terrain(loaded.spec)
    assert again == loaded
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-2, 8, 100), rng.uniform(1, 9, 100)
    assert_same_heights(again, m, x, y)

    # .npz with the 'elevation', dx/dy keys, spacing and zscale overridden from the spec
    npz2 = tmp_path / "dem2.npz"
    np.savez(npz2, elevation=m.heights, dx=9.0, dy=9.0)
    scaled = parse_terrain(f"dem:{npz2},spacing=0.25,zscale=2,origin=-2;1")
    assert isinstance(scaled, ElevationMap)
    assert scaled.spacing == (0.25, 0.25)
    np.testing.assert_allclose(scaled.height(x, y), 2 * m.height(x, y), atol=1e-9)
    assert parse_terrain(scaled.spec) == scaled

    npy = tmp_path / "map.npy"
    np.save(npy, m.heights)
    from_npy = parse_terrain(f"dem:{npy},spacing=0.25;0.5")
    assert from_npy.bounds == pytest.approx((0.0, 10.0, 0.0, 16.0))
    assert parse_terrain(from_npy.spec) == from_npy


def test_jacksboro_spec_round_trip():
    m = jacksboro_crop()
    assert m.spec == "dem:jacksboro,cell=0.1,rows=100:160,cols=200:270"
    q = parse_terrain(m.spec)
    assert q == m
    rng = np.random.default_rng(4)
    xmin, xmax, ymin, ymax = m.bounds
    assert_same_heights(q, m, rng.uniform(xmin, xmax, 50), rng.uniform(ymin, ymax, 50))
    assert "ElevationMap(shape=(60, 70)" in repr(m)


# ---------------------------------------------------------------------- errors
def test_out_of_map_names_first_offending_position():
    m = synthetic_map()
    with pytest.raises(OutOfMapError, match=r"x=8\.5, y=2\b") as err:
        m.jet([0.0, 8.5, 9.5], [2.0, 2.0, 3.0])
    assert (err.value.x, err.value.y) == (8.5, 2.0)
    assert err.value.bounds == pytest.approx((-2.0, 8.0, 1.0, 9.0))
    with pytest.raises(OutOfMapError, match=r"x=0, y=0\.5"):
        m.height(0.0, 0.5)
    with pytest.raises(OutOfMapError, match=r"x=nan"):
        m.normal(float("nan"), 2.0)
    with pytest.raises(OutOfMapError, match=r"y in \[1, 9\]"):
        m.check_inside(0.0, 9.01)
    # the boundary itself is inside
    m.check_inside([-2.0, 8.0], [1.0, 9.0])
    assert np.isfinite(m.jet([-2.0, 8.0], [1.0, 9.0])).all()
    Plane(0.1, 0.0).check_inside(1e9, -1e9)


def test_inf_cells_named():
    h = np.zeros((8, 9))
    h[3, 4] = np.inf
    h[6, 1] = np.inf
    with pytest.raises(
        TerrainError, match=r"2 inf cell\(s\), first at \(row, col\) = \(3, 4\)"
    ):
        ElevationMap(h, 1.0)


@pytest.mark.parametrize(
    ("heights", "spacing", "match"),
    [
        (np.zeros((5, 10)), 1.0, r"5 points along y \(rows\).*at least 6"),
        (np.zeros((10, 3)), 1.0, r"3 points along x \(columns\)"),
        (np.zeros(10), 1.0, r"2-D array, got shape \(10,\)"),
        (np.zeros((3, 4, 5)), 1.0, r"2-D array"),
        (np.zeros((6, 6)), 0.0, r"spacing must be positive"),
        (np.zeros((6, 6)), (1.0, -0.5), r"spacing must be positive"),
        (np.zeros((6, 6)), float("nan"), r"spacing must be positive and finite"),
    ],
)
def test_degenerate_grids(heights, spacing, match):
    with pytest.raises(TerrainError, match=match):
        ElevationMap(heights, spacing)


def test_in_memory_map_has_no_spec():
    with pytest.raises(TerrainError, match=r"in-memory.*dem:PATH"):
        _ = synthetic_map().spec


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("plane:slope=10", r"'plane:slope=10'.*unknown key 'slope'.*accepted forms"),
        ("plane:slope_deg=abc", r"slope_deg='abc' is not a number"),
        ("plane:slope_deg=10,slope_deg=20", r"key 'slope_deg' given twice"),
        ("plane:dir_deg=10", r"missing key 'slope_deg'"),
        ("plane:slope_deg=90", r"slope_deg=90 is not in \(-90, 90\)"),
        ("plane:slope_deg=10,height", r"item 'height' is not key=value"),
        ("plane:slope_deg=inf", r"slope_deg='inf' is not finite"),
        ("sinusoid:A=1,a=1,B=1", r"missing key\(s\) 'b'"),
        ("sinusoid:A=1,a=1,B=1,b=1,c=2", r"unknown key 'c'"),
        ("cube:side=1", r"unknown terrain kind 'cube'.*accepted forms: 'flat'"),
        ("flat:slope_deg=1", r"'flat' takes no parameters"),
        ("dem:", r"dem needs a PATH"),
        ("dem:jacksboro,cell=-1", r"cell=-1 must be positive"),
        ("dem:jacksboro,rows=a:b", r"rows='a:b' is not START:STOP"),
        ("dem:jacksboro,size=3", r"unknown key 'size'"),
        ("dem:/nonexistent/map.npz", r"does not exist"),
    ],
)
def test_bad_specs(spec, match):
    with pytest.raises(TerrainError, match=match):
        parse_terrain(spec)


def test_file_errors(tmp_path):
    npy = tmp_path / "h.npy"
    np.save(npy, np.zeros((8, 8)))
    with pytest.raises(TerrainError, match=r"has no spacing; pass spacing="):
        parse_terrain(f"dem:{npy}")
    npz = tmp_path / "h.npz"
    np.savez(npz, z=np.zeros((8, 8)))
    with pytest.raises(TerrainError, match=r"keys \['z'\]; expected 'heights' or 'elevation'"):
        ElevationMap.from_file(npz, spacing=1.0)
    txt = tmp_path / "h.txt"
    txt.write_text("1 2 3")
    with pytest.raises(TerrainError, match=r"unknown extension '.txt'"):
        ElevationMap.from_file(txt, spacing=1.0)


@pytest.mark.parametrize("slope", [math.pi / 2, -math.pi / 2, 2.0, float("nan")])
def test_plane_rejects_vertical_slopes(slope):
    with pytest.raises(TerrainError, match=r"slope"):
        Plane(slope, 0.0)
