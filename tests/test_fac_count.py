"""Exactness of the FAC counters: fast == brute force, closed forms, invariants, sampling."""

from __future__ import annotations

import numpy as np
import pytest
from grids import reference_mask, uniform_grid
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.fac import (
    AccelerationGrid,
    count,
    count_brute,
    count_fast,
    feasible_mask_2d,
    sample_feasible,
)

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])




@st.composite
def polytopes(draw, d: int, n_range: tuple[int, int]):
    """Random polytopes of several families on a d-dimensional grid."""
    n = draw(st.integers(*n_range))
    seed = draw(st.integers(0, 2**31 - 1))
    kind = draw(
        st.sampled_from(["random", "integer", "slab", "zeros", "box", "empty", "unbounded"])
    )
    rng = np.random.default_rng(seed)
    grid = uniform_grid(d, n)
    m = int(rng.integers(1, 13))
    if kind == "random":
        G = rng.normal(size=(m, d))  # noqa: N806
        h = rng.normal(size=m) * 4.0
    elif kind == "integer":  # exact ties on the odd/integer grids
        grid = uniform_grid(d, int(rng.choice([3, 5, 11, 21])) if d == 4 else 101)
        G = rng.integers(-2, 3, size=(m, d)).astype(float)  # noqa: N806
        h = rng.integers(-6, 7, size=m).astype(float) / rng.choice([1.0, 2.0])
    elif kind == "slab":  # two nearly parallel opposite rows
        g = rng.normal(size=d)
        w = float(rng.uniform(1e-3, 0.3))
        G = np.vstack([rng.normal(size=(m, d)), g, -g * (1.0 + 1e-7)])  # noqa: N806
        h = np.concatenate([rng.normal(size=m) * 4.0 + 6.0, [w], [w]])
    elif kind == "zeros":  # many exactly-zero coefficients
        G = rng.normal(size=(m, d)) * (rng.random((m, d)) < 0.5)  # noqa: N806
        h = rng.normal(size=m) * 3.0
    elif kind == "box":
        G = np.zeros((1, d))  # noqa: N806
        h = np.array([1.0])
    elif kind == "empty":
        G = rng.normal(size=(m, d))  # noqa: N806
        h = rng.normal(size=m) * 4.0
        G = np.vstack([G, np.eye(d)[0], -np.eye(d)[0]])  # noqa: N806
        h = np.concatenate([h, [-1.0], [-1.0]])
    else:  # unbounded polytope clipped only by the box
        G = rng.normal(size=(2, d))  # noqa: N806
        G[1] = np.abs(G[1]) * np.sign(G[0])
        h = rng.normal(size=2)
    return np.asarray(G, dtype=float), np.asarray(h, dtype=float), grid


@SETTINGS
@pytest.mark.parametrize(("d", "n_range"), [(2, (100, 100)), (4, (12, 20)), (3, (8, 30))])
@given(data=st.data())
def test_fast_equals_brute(d, n_range, data):
    G, h, grid = data.draw(polytopes(d, n_range))  # noqa: N806
    assert count_fast(G, h, grid) == count_brute(G, h, grid)


def _corner_value(g, corner):
    """The reference sum ``((g0 * c0 + g1 * c1) + ...)`` at one point, left to right."""
    s = g[0] * corner[0]
    for j in range(1, len(g)):
        s = s + g[j] * corner[j]
    return s


@st.composite
def many_rows(draw, d: int, n_range: tuple[int, int]):
    """30-90 rows, most redundant on the grid's box: far inside it, tangent to it at a corner
    (``h`` the reference sum there, or one ulp either side), or cutting it; some families on
    integer grids with integer rows (exact ties); a fifth of the rows with a zero or tiny
    last-axis coefficient."""
    n = draw(st.integers(*n_range))
    seed = draw(st.integers(0, 2**31 - 1))
    integer = draw(st.booleans())
    rng = np.random.default_rng(seed)
    m = int(rng.integers(30, 91))
    if integer:
        grid = uniform_grid(d, 11 if d == 4 else 21 if d == 3 else 101, -5.0, 5.0)
        G = rng.integers(-3, 4, size=(m, d)).astype(float)  # noqa: N806
    else:
        grid = uniform_grid(d, n)
        G = rng.normal(size=(m, d)) * rng.choice([1e-3, 1.0, 30.0], size=(m, 1))  # noqa: N806
    # rows the kernel cannot certify per column: a zero or tiny last-axis coefficient
    odd = rng.random(m)
    G[odd < 0.1, -1] = 0.0
    G[(odd >= 0.1) & (odd < 0.2), -1] *= 1e-11
    lo = np.array([ax[0] for ax in grid.axes])
    hi = np.array([ax[-1] for ax in grid.axes])
    h = np.empty(m)
    n_cut = int(rng.integers(0, 9))
    lone = int(rng.integers(n_cut, 8 * m))  # the row (if any) holding at one corner only
    for k in range(m):
        top = np.where(G[k] > 0, hi, lo)  # the box corner maximising row k
        bottom = np.where(G[k] > 0, lo, hi)
        s_top, s_bottom = _corner_value(G[k], top), _corner_value(G[k], bottom)
        if k < n_cut:  # cuts the box
            h[k] = s_bottom + (s_top - s_bottom) * rng.uniform(0.45, 0.95)
            if integer:
                h[k] = np.round(h[k])
        elif k == lone:  # holds at the opposite corner only
            h[k] = s_bottom
        else:
            kind = rng.integers(0, 4)
            if kind == 0:  # tangent at the corner (equality there)
                h[k] = s_top
            elif kind == 1:  # fails at that corner only (one ulp below)
                h[k] = np.nextafter(s_top, -np.inf)
            elif kind == 2:
                h[k] = np.nextafter(s_top, np.inf)
            else:  # well inside
                h[k] = s_top + abs(s_top - s_bottom) * rng.uniform(0.0, 0.5)
    perm = rng.permutation(m)
    return G[perm], h[perm], grid


@SETTINGS
@pytest.mark.parametrize(("d", "n_range"), [(4, (8, 16)), (3, (10, 30)), (2, (60, 100))])
@given(data=st.data())
def test_fast_equals_brute_many_rows(d, n_range, data):
    G, h, grid = data.draw(many_rows(d, n_range))  # noqa: N806
    assert count_fast(G, h, grid) == count_brute(G, h, grid)


def test_rows_tangent_to_the_box_at_a_corner():
    # integer rows on the integer grid: each row's reference sum equals h at exactly one
    # corner of the box (tangent: holds everywhere) or exceeds it there by 1 (fails there only)
    grid = uniform_grid(4, 11)
    G = np.array([[1.0, 2.0, -1.0, 3.0], [-2.0, 1.0, 1.0, -1.0], [0.0, 0.0, 1.0, 1.0]])  # noqa: N806
    top = np.abs(G).sum(axis=1) * 5.0
    assert count_fast(G, top, grid) == 11**4 == count_brute(G, top, grid)
    assert count_fast(G, top - 1.0, grid) == count_brute(G, top - 1.0, grid)
    assert count_fast(G[:2], top[:2] - 1.0, grid) == 11**4 - 2
    bottom = -top  # holds at the opposite corner only
    assert count_fast(G[:1], bottom[:1], grid) == 1 == count_brute(G[:1], bottom[:1], grid)
    assert count_fast(G[:1], bottom[:1] - 0.5, grid) == 0


def test_brute_matches_independent_mask():
    rng = np.random.default_rng(3)
    grid = uniform_grid(4, 9)
    G = rng.normal(size=(12, 4))  # noqa: N806
    h = rng.normal(size=12) * 3.0
    assert count_brute(G, h, grid) == int(reference_mask(G, h, grid).sum())


def test_ties_on_grid_points_exactly():
    # linspace(-5, 5, 11) holds the integers; u0 <= 2 keeps the 8 values -5..2 on axis 0
    grid = uniform_grid(4, 11)
    G = np.array([[1.0, 0.0, 0.0, 0.0]])  # noqa: N806
    assert count_fast(G, np.array([2.0]), grid) == 8 * 11**3
    G = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, -1.0]])  # noqa: N806
    assert count_fast(G, np.array([2.0, 2.0]), grid) == 5 * 11**3  # u3 in {-2..2}
    G = np.array([[1.0, 1.0, 1.0, 1.0]])  # noqa: N806
    for hv in (-3.0, 0.0, 2.0, 7.0):
        assert count_fast(G, np.array([hv]), grid) == count_brute(G, np.array([hv]), grid)


@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_box_constraint_product_of_axis_counts(d):
    grid = AccelerationGrid.with_arm(points=16, n_arm=d - 2) if d >= 2 else uniform_grid(1, 16)
    c = np.array([2.0, 7.5, 3.3, 11.0])[:d]
    G = np.vstack([np.eye(d), -np.eye(d)])  # noqa: N806
    h = np.concatenate([c, c])
    expected = 1
    for j, ax in enumerate(grid.axes):  # |u_j| <= c_j, counted by hand on each axis
        expected *= sum(1 for v in ax if abs(v) <= c[j])
    assert count_fast(G, h, grid) == expected == count_brute(G, h, grid)


@pytest.mark.parametrize(("d", "n"), [(2, 101), (4, 21)])
def test_half_space_through_centre(d, n):
    # sum of coordinates <= 0 on a symmetric odd grid: by the symmetry u -> -u the points are
    # split into a strict half and the hyperplane; on the integer-valued grid the hyperplane
    # count is the number of zero-sum index tuples (coefficient of x^0 in (sum_i x^i)^d)
    grid = uniform_grid(d, n, -(n // 2), n // 2)
    G = np.ones((1, d))  # noqa: N806
    poly = np.ones(n, dtype=np.int64)
    coef = np.array([1], dtype=np.int64)
    for _ in range(d):
        coef = np.convolve(coef, poly)
    on_plane = int(coef[(n - 1) * d // 2])
    assert count_fast(G, np.zeros(1), grid) == (n**d + on_plane) // 2
    # a generic direction: only the origin lies on the plane (u -> -u flips s exactly)
    G = np.array([[1.0, np.sqrt(2.0), np.sqrt(3.0), np.pi][:d]])  # noqa: N806
    assert count_fast(G, np.zeros(1), grid) == (n**d + 1) // 2 == count_brute(G, np.zeros(1), grid)


def test_thin_slab_counts_where_a_coarse_grid_sees_nothing():
    g = np.array([0.3, 0.11, -0.07, 0.05])
    G = np.vstack([g, -g])  # noqa: N806
    h = np.array([0.015, -0.011])  # 0.011 <= g . u <= 0.015
    coarse, fine = AccelerationGrid.with_arm(points=20), AccelerationGrid.with_arm(points=40)
    assert count_fast(G, h, coarse) == count_brute(G, h, coarse) == 0
    n_fine = count_fast(G, h, fine)
    assert n_fine == count_brute(G, h, fine)
    assert n_fine > 0


@SETTINGS
@given(polytopes(4, (12, 14)), st.floats(0.0, 3.0))
def test_relaxing_h_never_decreases(problem, dh):
    G, h, grid = problem  # noqa: N806
    assert count_fast(G, h + dh, grid) >= count_fast(G, h, grid)


def test_empty_constraint_set_counts_wholeuniform_grid():
    grid = uniform_grid(3, 7)
    assert count_fast(np.zeros((0, 3)), np.zeros(0), grid) == 7**3 == grid.size
    assert count_brute(np.zeros((0, 3)), np.zeros(0), grid) == 7**3


def test_count_dispatch_and_errors():
    grid = AccelerationGrid.base(points=10)
    G, h = np.eye(2), np.ones(2)  # noqa: N806
    assert count(G, h, grid) == count(G, h, grid, method="brute")
    with pytest.raises(InputError, match="method"):
        count(G, h, grid, method="slow")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="G must have shape"):
        count_fast(np.eye(3), np.ones(3), grid)
    with pytest.raises(InputError, match="h must have shape"):
        count_fast(G, np.ones(3), grid)
    with pytest.raises(InputError, match="G must be finite"):
        count_fast(np.array([[np.nan, 0.0]]), np.ones(1), grid)
    with pytest.raises(InputError, match="h must be finite"):
        count_brute(G, np.array([1.0, np.inf]), grid)


def test_grid_validation_and_accessors():
    with pytest.raises(InputError, match="'b'"):
        AccelerationGrid((0.0, 1.0), (1.0, 1.0), (3, 3), ("a", "b"))
    with pytest.raises(InputError, match="'a' needs points >= 2"):
        AccelerationGrid((0.0,), (1.0,), (1,), ("a",))
    with pytest.raises(InputError, match="equal lengths"):
        AccelerationGrid((0.0,), (1.0, 2.0), (3,), ("a",))
    grid = AccelerationGrid.with_arm()
    assert grid.ndim == 4 and grid.size == 100**4 and isinstance(grid.size, int)
    assert grid.names == ("vdot", "heading_accel", "phi1_ddot", "phi2_ddot")
    np.testing.assert_array_equal(grid.axes[0], np.linspace(-5.0, 5.0, 100))
    np.testing.assert_array_equal(grid.point((0, 99, 0, 99)), [-5.0, 20.0, -20.0, 20.0])
    with pytest.raises(InputError, match="outside"):
        grid.point((0, 100, 0, 0))
    assert AccelerationGrid.base().ndim == 2


def test_feasible_mask_2d_matches_brute_slice():
    rng = np.random.default_rng(7)
    grid = uniform_grid(4, 13)
    G = rng.normal(size=(10, 4))  # noqa: N806
    h = rng.normal(size=10) * 3.0 + 2.0
    full = reference_mask(G, h, grid)
    mask = feasible_mask_2d(G, h, grid, axes=(1, 3), fixed_index={0: 4, 2: 9})
    np.testing.assert_array_equal(mask, full[4, :, 9, :])
    default = feasible_mask_2d(G, h, grid)  # others at the value nearest 0 (index 6)
    np.testing.assert_array_equal(default, full[:, :, 6, 6])
    with pytest.raises(InputError, match="axes"):
        feasible_mask_2d(G, h, grid, axes=(1, 1))


def _is_feasible(G, h, pts):  # noqa: N803
    ok = np.ones(len(pts), dtype=bool)
    for k in range(len(h)):
        s = G[k, 0] * pts[:, 0]
        for j in range(1, G.shape[1]):
            s = s + G[k, j] * pts[:, j]
        ok &= s <= h[k]
    return ok


def test_sample_feasible_properties():
    rng = np.random.default_rng(11)
    grid = AccelerationGrid.with_arm(points=20)
    G = rng.normal(size=(12, 4)) / 10.0  # noqa: N806
    h = np.abs(rng.normal(size=12)) + 0.5
    fac = count_fast(G, h, grid)
    assert fac > 200
    pts = sample_feasible(G, h, grid, 100, seed=3)
    assert pts.shape == (100, 4)
    assert _is_feasible(G, h, pts).all()
    assert len(np.unique(pts, axis=0)) == 100
    np.testing.assert_array_equal(pts, sample_feasible(G, h, grid, 100, seed=3))
    assert not np.array_equal(pts, sample_feasible(G, h, grid, 100, seed=4))
    everything = sample_feasible(G, h, grid, 10**9)
    assert len(everything) == fac and _is_feasible(G, h, everything).all()
    assert len(np.unique(everything, axis=0)) == fac
    assert sample_feasible(G, h, grid, 0).shape == (0, 4)


def test_sample_feasible_spans_a_thin_slab():
    grid = AccelerationGrid.with_arm(points=40)
    g = np.array([0.3, 0.11, -0.07, 0.05])
    G = np.vstack([g, -g])  # noqa: N806
    h = np.array([0.01, 0.01])
    fac = count_fast(G, h, grid)
    pts = sample_feasible(G, h, grid, 50, seed=0)
    assert len(pts) == min(50, fac) and _is_feasible(G, h, pts).all()
    # the slab crosses the whole vdot range: the samples reach both ends of it
    assert pts[:, 0].min() < -4.0 and pts[:, 0].max() > 4.0
    assert sample_feasible(G, np.array([-1.0, -1.0]), grid, 10).shape == (0, 4)
