"""The FAC estimate: coverage of its interval, the certified upper bound, stopping, exact paths."""

from __future__ import annotations

import json

import numpy as np
import pytest
from grids import reference_mask, uniform_grid
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.fac import (
    AccelerationGrid,
    FacEstimate,
    count_brute,
    count_fast,
    count_upper_bound,
    estimate_count,
    feasible_box,
    feasible_points,
)

SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SEEDS = range(100)
MAX_MISSES = 12




def _random_4d(seed: int, rows: int, radius: float, points: int):
    """``rows`` random half-spaces around a random centre: feasible regions of various sizes."""
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(rows, 4))  # noqa: N806
    G /= np.linalg.norm(G, axis=1, keepdims=True)
    centre = rng.uniform(-2.0, 2.0, size=4)
    h = G @ centre + radius * rng.uniform(0.5, 1.5, size=rows)
    return G, h, uniform_grid(4, points)


@pytest.fixture(scope="module")
def stability_problem():
    from mm_fac.motion.state import State
    from mm_fac.robot.model import load_robot
    from mm_fac.stability.map import stability_map
    from mm_fac.world.terrain import Sinusoid

    m = stability_map(load_robot("paper"), Sinusoid(0.3, 0.5, 0.3, 0.5),
                      State(1.0, -2.0, 0.4, 0.6, 0.2, arm_angles=[0.1, -0.2],
                            arm_rates=[0.2, 0.1]))
    return m.G, m.h, AccelerationGrid.with_arm(points=30)


PROBLEMS_4D = {  # name: (seed, rows, radius, points per axis)
    "large": (1, 8, 4.0, 20),
    "medium": (2, 14, 1.5, 30),
    "small": (3, 20, 0.6, 40),
}

# two settings: many looks (Bonferroni over K = 25 looks), and a single look (plain
# Clopper-Pearson at 95 %: the tightest interval, where a too-narrow one shows first)
CONFIGS = {
    "looks": dict(half_width=0.01, batch=2_000, max_samples=50_000),
    "single": dict(half_width=0.01, batch=3_000, max_samples=3_000),
}


def _misses(G, h, grid, exact, config):  # noqa: N803
    misses = 0
    for seed in SEEDS:
        est = estimate_count(G, h, grid, seed=seed, force_estimate=True, **config)
        assert not est.exact and est.samples > 0
        lo, hi = est.interval
        assert 0.0 <= lo <= est.count <= hi <= est.upper_bound
        misses += not lo <= exact <= hi
    return misses


@pytest.mark.parametrize("config", CONFIGS, ids=str)
@pytest.mark.parametrize("name", PROBLEMS_4D, ids=str)
def test_interval_covers_the_exact_count_on_random_4d(name, config):
    """Over 100 seeds, at most 12 intervals miss the exact count (``count_brute``).

    Each seed's interval misses with probability <= 0.05 (95 % confidence), independently
    across seeds, so the misses are at most Binomial(100, 0.05): P(misses >= 13) <= 0.0015. A
    correct estimator passes (the seeds are fixed, so the test does not flake), while an
    interval whose real coverage were 80 % would fail with probability 0.97 (misses ~
    Binomial(100, 0.2), P(<= 12) = 0.025), one at 70 % with probability 0.99998.
    """
    G, h, grid = _random_4d(*PROBLEMS_4D[name])  # noqa: N806
    exact = count_brute(G, h, grid)
    assert 0 < exact < grid.size
    assert _misses(G, h, grid, exact, CONFIGS[config]) <= MAX_MISSES


@pytest.mark.parametrize("config", CONFIGS, ids=str)
def test_interval_covers_the_exact_count_on_a_stability_map(stability_problem, config):
    """The paper robot's 4-D map on the 30-point grid; the binomial bound as above."""
    G, h, grid = stability_problem  # noqa: N806
    exact = count_brute(G, h, grid)
    assert 0 < exact < grid.size
    assert _misses(G, h, grid, exact, CONFIGS[config]) <= MAX_MISSES


def test_interval_covers_a_known_8d_count():
    """8-D, 100 points per axis: ``u0 + 0.7 u1 <= 0.3`` and ``-u0 + u1 <= 2`` with six free axes.

    The zero coefficients add ``0.0`` to the reference sums, so the count is the 2-D count
    times ``100**6``. 40 seeds, at most 7 misses (P(>= 8 | Binomial(40, 0.05)) = 0.0015).
    """
    d = 8
    G = np.zeros((2, d))  # noqa: N806
    G[0, :2] = (1.0, 0.7)
    G[1, :2] = (-1.0, 1.0)
    h = np.array([0.3, 2.0])
    exact = count_brute(G[:, :2], h, uniform_grid(2, 100)) * 100**6
    grid = uniform_grid(d, 100)
    misses = 0
    for seed in range(40):
        est = estimate_count(G, h, grid, seed=seed)
        assert not est.exact and est.half_width <= 0.002
        misses += not est.interval[0] <= exact <= est.interval[1]
    assert misses <= 7


def test_feasible_matches_count_brute():
    """The sampler's point test is the reference expression: all grid points, summed."""
    for seed in range(5):
        G, h, grid = _random_4d(seed, 12, 2.0, 12)  # noqa: N806
        mesh = np.meshgrid(*grid.axes, indexing="ij")
        u = np.column_stack([a.ravel() for a in mesh])
        assert int(feasible_points(G, h, u).sum()) == count_brute(G, h, grid)


@st.composite
def polytopes(draw):
    """Random polytopes of several families (ties, slabs, empty, unbounded) on small grids."""
    d = draw(st.integers(1, 4))
    n = draw(st.integers(2, 12 if d == 4 else 25))
    seed = draw(st.integers(0, 2**31 - 1))
    kind = draw(st.sampled_from(["random", "integer", "slab", "empty", "point", "none"]))
    rng = np.random.default_rng(seed)
    grid = uniform_grid(d, n)
    m = int(rng.integers(1, 13))
    if kind == "random":
        G = rng.normal(size=(m, d))  # noqa: N806
        h = rng.normal(size=m) * 4.0
    elif kind == "integer":  # rows through grid points: ties on the odd grids
        grid = uniform_grid(d, int(rng.choice([3, 5, 11, 21])))
        G = rng.integers(-2, 3, size=(m, d)).astype(float)  # noqa: N806
        h = rng.integers(-6, 7, size=m).astype(float) / rng.choice([1.0, 2.0])
    elif kind == "slab":  # two nearly parallel opposite rows
        g = rng.normal(size=d)
        w = float(rng.uniform(1e-3, 0.3))
        G = np.vstack([rng.normal(size=(m, d)), g, -g * (1.0 + 1e-7)])  # noqa: N806
        h = np.r_[rng.normal(size=m) * 4.0 + 6.0, w, w]
    elif kind == "empty":
        g = rng.normal(size=d)
        G = np.vstack([g, -g])  # noqa: N806
        h = np.array([-0.5, -0.5])
    elif kind == "point":  # exactly one grid value per axis: u_j <= v_j and -u_j <= -v_j
        grid = uniform_grid(d, 11)
        v = rng.integers(-5, 6, size=d).astype(float)
        G = np.vstack([np.eye(d), -np.eye(d)])  # noqa: N806
        h = np.r_[v, -v]
    else:  # no rows
        G, h = np.zeros((0, d)), np.zeros(0)  # noqa: N806
    return G, h, grid


@SETTINGS
@given(polytopes())
def test_every_feasible_point_lies_in_the_box(problem):
    G, h, grid = problem  # noqa: N806
    mask = reference_mask(G, h, grid) if len(h) else np.ones(grid.points, dtype=bool)
    box = feasible_box(G, h, grid)
    bound = count_upper_bound(G, h, grid)
    assert bound >= int(mask.sum()) == count_brute(G, h, grid)
    if box is None:
        assert bound == 0 and not mask.any()
        return
    idx = np.nonzero(mask)
    for j, (first, last) in enumerate(box):
        assert 0 <= first <= last < grid.points[j]
        assert np.all((idx[j] >= first) & (idx[j] <= last))
    assert bound == int(np.prod([last - first + 1 for first, last in box]))


def test_upper_bound_is_zero_for_an_infeasible_problem():
    grid = uniform_grid(3, 20)
    G = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # noqa: N806
    h = np.array([-1.0, -1.0])  # u0 <= -1 and u0 >= 1
    assert feasible_box(G, h, grid) is None
    assert count_upper_bound(G, h, grid) == 0
    est = estimate_count(G, h, grid, force_estimate=True)
    assert est.exact and est.count == 0.0 and est.interval == (0.0, 0.0)
    assert est.samples == 0 and est.upper_bound == 0
    est8 = estimate_count(np.c_[G, np.zeros((2, 5))], h, uniform_grid(8, 100))
    assert est8.exact and est8.count == 0.0 and est8.upper_bound == 0


def test_box_keeps_boundary_ties():
    """Rows through grid values exactly (``u0 = 0``, ``u1 <= 1``): the box keeps those values."""
    grid = uniform_grid(2, 11)
    G = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])  # noqa: N806
    h = np.array([0.0, 0.0, 1.0])
    assert feasible_box(G, h, grid) == ((5, 5), (0, 6))
    assert count_upper_bound(G, h, grid) == count_brute(G, h, grid) == 7


def test_upper_bound_on_a_stability_map(stability_problem):
    G, h, grid = stability_problem  # noqa: N806
    grid100 = AccelerationGrid.with_arm(points=100)
    for g in (grid, grid100):
        assert count_fast(G, h, g) <= count_upper_bound(G, h, g) <= g.size


@pytest.mark.parametrize("half_width", [0.002, 0.005, 0.02])
def test_half_width_target_is_met(stability_problem, half_width):
    G, h, grid = stability_problem  # noqa: N806
    est = estimate_count(G, h, grid, half_width=half_width, force_estimate=True)
    assert est.samples < 2_000_000
    assert est.half_width <= half_width
    assert (est.interval[1] - est.interval[0]) / 2 / est.grid_size <= half_width


def test_half_width_target_on_8d():
    rng = np.random.default_rng(5)
    d = 8
    G = np.vstack([rng.normal(size=(8, d)), np.eye(d), -np.eye(d)])  # noqa: N806
    h = np.r_[rng.uniform(1, 6, size=8), rng.uniform(1, 5, size=2 * d)]
    grid = uniform_grid(d, 100)
    for half_width in (0.002, 1e-4):
        est = estimate_count(G, h, grid, half_width=half_width)
        assert not est.exact and est.half_width <= half_width
        assert 0.0 <= est.interval[0] <= est.count <= est.interval[1] <= est.upper_bound
    # a half-space through the centre: the box is the whole grid and the fraction near 1/2
    est = estimate_count(np.ones((1, d)), np.zeros(1), grid)
    assert est.upper_bound == grid.size and est.half_width <= 0.002
    assert est.fraction_interval[0] < 0.5 < est.fraction_interval[1]


def test_max_samples_stops_sampling(stability_problem):
    G, h, grid = stability_problem  # noqa: N806
    est = estimate_count(G, h, grid, half_width=1e-5, max_samples=25_000, batch=10_000,
                         force_estimate=True)
    assert est.samples == 25_000 and est.half_width > 1e-5


def test_deterministic_per_seed(stability_problem):
    G, h, grid = stability_problem  # noqa: N806
    a = estimate_count(G, h, grid, seed=7, force_estimate=True)
    b = estimate_count(G, h, grid, seed=7, force_estimate=True)
    c = estimate_count(G, h, grid, seed=8, force_estimate=True)
    assert a == b
    assert a.count != c.count


def test_exact_path_for_small_grids(stability_problem):
    G, h, grid = stability_problem  # noqa: N806
    exact = count_brute(G, h, grid)
    est = estimate_count(G, h, grid)
    assert est.exact and est.count == exact and est.interval == (exact, exact)
    assert est.samples == 0 and est.grid_size == grid.size
    assert exact <= est.upper_bound <= grid.size
    big = AccelerationGrid.with_arm(points=100)
    est = estimate_count(G, h, big)
    assert est.exact and est.count == count_fast(G, h, big)
    # no rows: the whole grid, exactly, even on an 8-D grid
    est = estimate_count(np.zeros((0, 8)), np.zeros(0), uniform_grid(8, 100))
    assert est.exact and est.count == 100**8 == est.upper_bound


def test_fraction_normalized_and_dict(stability_problem):
    G, h, grid = stability_problem  # noqa: N806
    est = estimate_count(G, h, grid, force_estimate=True)
    lo, hi = est.interval
    assert est.fraction == est.count / grid.size
    assert est.fraction_interval == (lo / grid.size, hi / grid.size)
    value, (nlo, nhi) = est.normalized(1000)
    assert (value, nlo, nhi) == (est.count / 1000, lo / 1000, hi / 1000)
    data = json.loads(json.dumps(est.as_dict()))
    assert data["samples"] == est.samples and data["interval"] == [lo, hi]
    assert data["fraction"] == est.fraction and data["exact"] is False
    with pytest.raises(InputError, match="reference"):
        est.normalized(0)
    with pytest.raises(AttributeError):
        est.count = 1.0  # frozen
    assert isinstance(est, FacEstimate)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(G=np.zeros((3, 3))), "G must have shape"),
        (dict(G=np.zeros(4)), "G must have shape"),
        (dict(h=np.zeros(2)), "h must have shape"),
        (dict(h=np.full(3, np.nan)), "finite"),
        (dict(grid="grid"), "AccelerationGrid"),
        (dict(half_width=0.0), "half_width"),
        (dict(half_width=0.5), "half_width"),
        (dict(half_width="x"), "half_width"),
        (dict(confidence=1.0), "confidence"),
        (dict(confidence=0.0), "confidence"),
        (dict(seed=-1), "seed"),
        (dict(seed=1.5), "seed"),
        (dict(seed=True), "seed"),
        (dict(max_samples=0), "max_samples"),
        (dict(batch=0), "batch"),
    ],
)
def test_input_errors(kwargs, match):
    args = dict(G=np.ones((3, 4)), h=np.ones(3), grid=uniform_grid(4, 10))
    args.update(kwargs)
    G, h, grid = args.pop("G"), args.pop("h"), args.pop("grid")  # noqa: N806
    with pytest.raises(InputError, match=match):
        estimate_count(G, h, grid, **args)
