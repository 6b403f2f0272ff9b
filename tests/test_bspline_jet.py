"""The one-pass B-spline jet (mm_fac.world.bspline) against FITPACK's own evaluation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RectBivariateSpline

from mm_fac.world.bspline import spline_jet
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import JET_DERIVATIVES


def _fitted(seed, nx, ny, spacing=(0.1, 0.2)):
    rng = np.random.default_rng(seed)
    xs = -1.0 + spacing[0] * np.arange(nx)
    ys = 2.0 + spacing[1] * np.arange(ny)
    values = rng.normal(0.0, 0.3, (ny, nx)) + np.sin(xs)[None, :] * np.cos(ys)[:, None]
    spline = RectBivariateSpline(ys, xs, values, kx=5, ky=5, s=0)
    ty, tx, flat = spline.tck
    return spline, xs, ys, (ty, tx, flat.reshape(ty.size - 6, tx.size - 6))


def _fitpack_jet(spline, x, y):
    """FITPACK's parder, once per derivative: the independent evaluation."""
    return np.stack([spline.ev(y, x, dx=j, dy=i) for i, j in JET_DERIVATIVES], axis=1)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), nx=st.integers(6, 40), ny=st.integers(6, 40))
def test_the_jet_equals_fitpacks_at_random_points_nodes_and_edges(seed, nx, ny):
    spline, xs, ys, tck = _fitted(seed, nx, ny)
    rng = np.random.default_rng(seed + 1)
    x = np.concatenate([rng.uniform(xs[0], xs[-1], 50), xs[[0, -1, nx // 2]],
                        [xs[0], xs[-1], xs[-1]]])
    y = np.concatenate([rng.uniform(ys[0], ys[-1], 50), ys[[0, -1, ny // 2]],
                        [ys[-1], ys[0], ys[-1]]])  # the corners, the knots at the nodes
    ours, theirs = spline_jet(*tck, 5, x, y), _fitpack_jet(spline, x, y)
    scale = np.max(np.abs(theirs), axis=0) + 1.0
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9 * scale.max())
    np.testing.assert_allclose(ours[:, 0], spline.ev(y, x), rtol=0, atol=1e-12 * scale[0])


def test_a_map_interpolates_its_nodes_one_spline_or_patched():
    """Single and patched maps both go through it: exact at the nodes (height column)."""
    rng = np.random.default_rng(5)
    big = ElevationMap.SINGLE_PATCH + 40  # several patches beyond it
    for n in (30, big):
        heights = rng.normal(0.0, 0.2, (n, n))
        grid = ElevationMap(heights, spacing=(0.1, 0.1), origin=(0.0, 0.0))
        assert (grid._patches.counts == (1, 1)) == (n == 30)
        rows, cols = rng.integers(0, n, 40), rng.integers(0, n, 40)
        jet = grid.jet(cols * 0.1, rows * 0.1)
        np.testing.assert_allclose(jet[:, 0], heights[rows, cols], atol=1e-9)


def test_no_points_no_rows():
    _, _, _, tck = _fitted(0, 8, 8)
    assert spline_jet(*tck, 5, np.array([]), np.array([])).shape == (0, 10)


@pytest.mark.parametrize("degree", [4, 5])  # FITPACK needs the order below the degree
def test_other_degrees_too(degree):
    rng = np.random.default_rng(degree)
    xs, ys = np.linspace(0, 1, 12), np.linspace(0, 2, 9)
    spline = RectBivariateSpline(ys, xs, rng.normal(size=(9, 12)), kx=degree, ky=degree, s=0)
    ty, tx, flat = spline.tck
    tck = (ty, tx, flat.reshape(ty.size - degree - 1, tx.size - degree - 1))
    x, y = rng.uniform(0, 1, 30), rng.uniform(0, 2, 30)
    theirs = _fitpack_jet(spline, x, y)
    np.testing.assert_allclose(spline_jet(*tck, degree, x, y), theirs, rtol=0,
                               atol=1e-9 * (np.abs(theirs).max() + 1))
