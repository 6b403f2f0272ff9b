"""Elevation maps: patch interpolation, unknown cells, hole filling."""

from __future__ import annotations

import numpy as np
import pytest

from mm_fac.errors import OutOfMapError, TerrainError, UnknownGroundError
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.patches import smootherstep
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Sinusoid

SINUSOID = Sinusoid(0.3, 0.5, 0.3, 0.5)
STEP = 0.1


def sampled(nx: int = 300, ny: int = 250) -> np.ndarray:
    xs, ys = np.arange(nx) * STEP, np.arange(ny) * STEP
    return SINUSOID.height(xs[None, :], ys[:, None])


@pytest.fixture(scope="module")
def patched() -> ElevationMap:
    """300 x 250 nodes at 0.1 m, forced into 64-cell patches (5 x 4)."""
    old = ElevationMap.SINGLE_PATCH
    ElevationMap.SINGLE_PATCH = 50
    try:
        m = ElevationMap(sampled(), STEP)
    finally:
        ElevationMap.SINGLE_PATCH = old
    assert m._patches.counts == (5, 4)
    return m


def test_smootherstep_is_a_c4_step():
    s = smootherstep(np.array([0.0, 0.5, 1.0]))
    assert np.allclose(s[0], [0.0, 0.5, 1.0]) and np.all(s[1:, [0, 2]] == 0)
    x, e = np.array([0.37]), 1e-6
    for m in range(3):
        fd = (smootherstep(x + e)[m] - smootherstep(x - e)[m]) / (2 * e)
        assert fd == pytest.approx(smootherstep(x)[m + 1], rel=1e-6)


def test_patches_interpolate_the_nodes(patched):
    h = sampled()
    xs, ys = np.arange(300) * STEP, np.arange(250) * STEP
    X, Y = np.meshgrid(xs, ys)  # noqa: N806
    assert np.abs(patched.height(X, Y) - h).max() < 1e-12


def test_patches_match_the_analytic_jet(patched):
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 29.9, 3000), rng.uniform(0, 24.9, 3000)
    err = np.abs(patched.jet(x, y) - SINUSOID.jet(x, y)).max(axis=0)
    # height, slopes, curvatures, third derivatives (0.1 m cells, 12.6 m wavelength)
    assert err[0] < 1e-9 and err[1:3].max() < 1e-8 and err[3:6].max() < 1e-6
    assert err[6:].max() < 1e-4


@pytest.mark.parametrize("border", [6.4 - 0.4, 6.4, 6.4 + 0.4, 12.8 - 0.4, 12.8 + 0.4])
def test_jet_is_continuous_across_patch_borders(patched, border):
    e = 1e-10
    for y in (3.3, 6.4, 12.8 + 0.37):
        left, right = patched.jet(border - e, y), patched.jet(border + e, y)
        assert np.abs(left - right).max() < 1e-9
        below, above = patched.jet(y, border - e), patched.jet(y, border + e)
        assert np.abs(below - above).max() < 1e-9


def test_patches_agree_with_one_spline_away_from_the_edges(patched):
    single = ElevationMap(sampled(), STEP)
    assert single._patches.counts == (1, 1)
    x = np.linspace(3, 27, 50)
    assert np.abs(single.jet(x, x * 0.8) - patched.jet(x, x * 0.8))[..., :6].max() < 1e-6


def holed() -> np.ndarray:
    h = sampled(60, 50)
    h[20, 30] = h[20, 31] = h[21, 30] = np.nan  # 3 cells at (3.0, 2.0) m
    h[35:45, 5:15] = np.nan  # 100 cells
    return h


def test_queries_near_unknown_cells_raise():
    m = ElevationMap(holed(), STEP)
    with pytest.raises(UnknownGroundError, match=r"nearest unknown cell is \(row, col\) = "
                                                 r"\(20, 31\)") as info:
        m.height(3.55, 2.0)
    assert isinstance(info.value, OutOfMapError) and info.value.cell == (20, 31)
    with pytest.raises(UnknownGroundError):
        m.normal([1.0, 3.0], [1.0, 2.5])
    # support: rows i-5..i+6, cols j-5..j+6 of the point's cell (i, j)
    assert np.isfinite(m.height(3.71, 2.0)) and np.isfinite(m.height(2.39, 2.0))
    with pytest.raises(UnknownGroundError):
        m.height(2.41, 2.0)
    far = m.jet(5.5, 0.5)
    assert np.abs(far - SINUSOID.jet(5.5, 0.5)).max() < 1e-3
    assert m.known.sum() == 60 * 50 - 103


def test_fill_holes_fills_small_enclosed_holes_only():
    variance = np.where(np.isnan(holed()), np.nan, 0.01)
    m = ElevationMap(holed(), STEP, variance=variance, metadata={"crs": "local"})
    filled = m.fill_holes(5)
    assert filled.metadata["crs"] == "local"
    assert filled.metadata["filled"] == {"method": "harmonic", "max_cells": 5, "regions": 1,
                                         "cells": 3}
    assert np.isnan(filled.heights).sum() == 100
    assert abs(filled.heights[20, 30] - sampled(60, 50)[20, 30]) < 1e-3
    assert filled.height(3.0, 2.0) == pytest.approx(filled.heights[20, 30], abs=1e-12)
    assert filled.variance(3.0, 2.0) == pytest.approx(0.01)
    with pytest.raises(UnknownGroundError):
        filled.height(1.0, 4.0)
    assert m.fill_holes(200).metadata["filled"]["cells"] == 103
    edge = sampled(20, 20)
    edge[0, 3] = np.nan
    assert ElevationMap(edge, STEP).fill_holes(10).metadata["filled"]["cells"] == 0


def test_variance_is_bilinear():
    var = np.zeros((8, 8))
    var[:, 4:] = 1.0
    m = ElevationMap(np.zeros((8, 8)), 1.0, variance=var)
    assert m.variance([3.25, 3.5, 5.0], 2.0) == pytest.approx([0.25, 0.5, 1.0])
    with pytest.raises(TerrainError, match="no variance layer"):
        ElevationMap(np.zeros((8, 8)), 1.0).variance(1.0, 1.0)


def test_fill_spec_round_trip(tmp_path):
    path = tmp_path / "holed.npz"
    np.savez(path, heights=holed(), spacing=STEP)
    m = parse_terrain(f"dem:{path},fill=5")
    assert isinstance(m, ElevationMap) and m.metadata["filled"]["cells"] == 3
    assert m.spec == f"dem:{path},fill=5" and parse_terrain(m.spec) == m
    with pytest.raises(TerrainError, match=r"fill='x' is not a cell count"):
        parse_terrain(f"dem:{path},fill=x")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"heights": np.full((8, 8), np.nan)}, r"all unknown \(NaN\)"),
        ({"variance": np.zeros((7, 8))}, r"variance has shape \(7, 8\)"),
        ({"variance": -np.ones((8, 8))}, r"variance must be >= 0"),
    ],
)
def test_construction_errors(kwargs, match):
    args = {"heights": np.zeros((8, 8)), "spacing": 1.0} | kwargs
    with pytest.raises(TerrainError, match=match):
        ElevationMap(**args)
    with pytest.raises(TerrainError, match="max_cells must be >= 0"):
        ElevationMap(np.zeros((8, 8))).fill_holes(-1)
