r"""Estimating FAC on grids too large to count: a sampled count with a confidence interval.

Exact counting (:mod:`mm_fac.fac.counting`) is feasible up to about ``100**4`` points; an arm with
more joints gives ``100**6`` to ``100**8`` points. :func:`estimate_count` then returns an
estimate with a confidence interval that covers the true count with probability at least the
stated confidence, whatever the polytope:

1. **Bounding box** (:func:`feasible_box`, :func:`count_upper_bound`). One LP per axis
   direction (``scipy.optimize.linprog(method="highs")``) bounds each coordinate over the
   polytope ``{u in the grid's box : G u <= h + delta}``, where ``delta`` covers the rounding
   error of the reference sums (a grid point the float64 reference accepts satisfies the real
   inequalities up to ``delta``). The LP's solution is not trusted: each bound is recomputed
   from the LP's dual multipliers ``y >= 0`` by weak duality,
   ``min c.u >= sum_j min(r_j lower_j, r_j upper_j) - y.(h + delta)`` with ``r = c + G^T y``
   (valid for *any* ``y >= 0``, so solver tolerances cannot make it wrong), then widened by
   ``1e-9`` times the magnitude of its terms against the float error of that evaluation. The
   grid points inside the widened box are therefore a superset of the feasible grid points:
   their number is an exact upper bound on the count. An infeasible LP gives the bound 0 only
   when a phase-1 LP's duals certify it (``min over the box of y.G u > y.(h + delta)``);
   otherwise the whole grid is kept.
2. **Sampling inside the box.** Grid points are drawn i.i.d. uniformly from the box (each axis
   an index uniform over the box's index range on that axis, independently), and decided with
   the reference expression of :func:`mm_fac.fac.counting.count_brute` (``s = G[k, 0] * u0;
   s = s + G[k, 1] * u1; ...; s <= h[k]``, float64, left to right). The feasible fraction
   ``q`` of the box is a Bernoulli mean; the count is ``q * box_size`` exactly, because no
   feasible point lies outside the box.
3. **Interval.** Clopper-Pearson (exact binomial, via ``scipy.stats.beta``) on ``q``, scaled by
   the box size. Sampling stops at the first *look* whose half-width on the grid fraction is
   ``<= half_width``; the looks are fixed in advance at ``batch, 2 batch, ...`` samples up to
   ``max_samples`` (``K = ceil(max_samples / batch)`` looks), and each look's interval is taken
   at level ``1 - (1 - confidence) / K``. By the union bound, the probability that *any* look's
   interval misses the true count is at most ``1 - confidence``, so the interval reported at the
   (data-dependent) stopping look covers with probability ``>= confidence`` (Bonferroni over the
   looks; a Clopper-Pearson interval at a fixed sample size covers with probability at least its
   level for every true fraction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mm_fac.errors import InputError
from mm_fac.fac.box import box_size, feasible_box
from mm_fac.fac.counting import count_fast
from mm_fac.fac.grid import (
    COUNT_LIMITS,
    AccelerationGrid,
    check_problem,
    count_work,
    feasible_points,
)

__all__ = ["FacEstimate", "estimate_count"]



@dataclass(frozen=True)
class FacEstimate:
    """An estimated (or exact) FAC with a confidence interval, in grid points.

    Attributes
    ----------
    count : float
        Estimated number of feasible grid points (exact if ``exact``).
    interval : tuple of float
        ``(low, high)``: covers the true count with probability ``>= confidence``; within
        ``[0, upper_bound]``. ``(count, count)`` if ``exact``.
    confidence : float
        Coverage probability of ``interval``, e.g. ``0.95``.
    samples : int
        Grid points evaluated (0 for an exact result).
    exact : bool
        True if ``count`` is the exact count (small grid, empty box or no rows).
    upper_bound : int
        Exact upper bound on the count: the grid points inside the certified bounding box of
        the feasible polytope (:func:`count_upper_bound`).
    grid_size : int
        Number of grid points, ``prod(points)``.
    """

    count: float
    interval: tuple[float, float]
    confidence: float
    samples: int
    exact: bool
    upper_bound: int
    grid_size: int

    @property
    def fraction(self) -> float:
        """The count as a share of the grid, ``count / grid_size``."""
        return self.count / self.grid_size

    @property
    def fraction_interval(self) -> tuple[float, float]:
        """``interval / grid_size``: the confidence interval on the share of the grid."""
        lo, hi = self.interval
        return lo / self.grid_size, hi / self.grid_size

    @property
    def half_width(self) -> float:
        """Half the interval's width as a share of the grid (0 if exact)."""
        lo, hi = self.fraction_interval
        return (hi - lo) / 2.0

    def normalized(self, reference: int) -> tuple[float, tuple[float, float]]:
        """``(count / reference, (low / reference, high / reference))``, e.g. flat-ground FAC.

        Raises
        ------
        InputError
            If ``reference`` is not an int ``> 0``.
        """
        if isinstance(reference, bool) or not isinstance(reference, int | np.integer) or (
                reference <= 0):
            raise InputError(f"reference must be an int > 0, got {reference!r}")
        ref = int(reference)
        lo, hi = self.interval
        return self.count / ref, (lo / ref, hi / ref)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields plus ``fraction`` and ``fraction_interval``."""
        return {
            "count": float(self.count),
            "interval": [float(self.interval[0]), float(self.interval[1])],
            "confidence": float(self.confidence),
            "samples": int(self.samples),
            "exact": bool(self.exact),
            "upper_bound": int(self.upper_bound),
            "grid_size": int(self.grid_size),
            "fraction": float(self.fraction),
            "fraction_interval": list(self.fraction_interval),
        }


def _clopper_pearson(x: int, n: int, alpha: float) -> tuple[float, float]:
    """Two-sided exact binomial interval of level ``1 - alpha`` on a proportion."""
    from scipy.stats import beta

    lo = 0.0 if x == 0 else float(beta.ppf(alpha / 2.0, x, n - x + 1))
    hi = 1.0 if x == n else float(beta.ppf(1.0 - alpha / 2.0, x + 1, n - x))
    return lo, hi


def _positive_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InputError(f"{name} must be an int >= {minimum}, got {value!r}")
    return int(value)


def _open_unit(name: str, value: Any, upper: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number in (0, {upper}), got {value!r}") from exc
    if isinstance(value, bool) or not 0.0 < v < upper:
        raise InputError(f"{name} must be a number in (0, {upper}), got {value!r}")
    return v


def estimate_count(
    G: np.ndarray,  # noqa: N803
    h: np.ndarray,
    grid: AccelerationGrid,
    *,
    half_width: float = 0.002,
    confidence: float = 0.95,
    seed: int = 0,
    max_samples: int = 2_000_000,
    batch: int = 100_000,
    force_estimate: bool = False,
) -> FacEstimate:
    """FAC of ``G u <= h`` on ``grid``: exact if cheap, else sampled with a confidence interval.

    Parameters
    ----------
    G : array_like, shape (m, d)
        Constraint matrix (see :func:`mm_fac.fac.counting.count_brute`).
    h : array_like, shape (m,)
        Right-hand sides.
    grid : AccelerationGrid
        The ``d``-dimensional control grid.
    half_width : float
        Target half-width of the interval as a share of the grid, in ``(0, 0.5)``.
    confidence : float
        Coverage probability of the interval, in ``(0, 1)``.
    seed : int
        Seed of the sampler (``numpy.random.default_rng``), ``>= 0``; equal seeds (and
        ``batch``) give equal results.
    max_samples : int
        Most grid points evaluated; the interval may be wider than ``half_width`` if reached.
    batch : int
        Samples per look; the looks are at ``batch, 2 batch, ...`` up to ``max_samples``, and
        each is taken at level ``1 - (1 - confidence) / ceil(max_samples / batch)``.
    force_estimate : bool
        Sample even when an exact count would be cheap (for tests).

    Returns
    -------
    FacEstimate
        Exact (``exact=True``, ``samples=0``) if ``count_work(grid.points) <=
        COUNT_LIMITS["fast"]`` (unless ``force_estimate``), if the certified bounding box is
        empty (count 0) or if there are no rows (count ``grid.size``); otherwise the sampled
        estimate (see the module docstring for the method and its coverage).

    Raises
    ------
    InputError
        On malformed ``G``, ``h``, ``grid`` or options (the message names the argument).
    """
    g_arr, h_arr = check_problem(G, h, grid)
    half_width = _open_unit("half_width", half_width, 0.5)
    confidence = _open_unit("confidence", confidence, 1.0)
    seed = _positive_int("seed", seed, 0)
    max_samples = _positive_int("max_samples", max_samples, 1)
    batch = min(_positive_int("batch", batch, 1), max_samples)
    size = grid.size
    box = feasible_box(g_arr, h_arr, grid)
    bound = box_size(box)

    def exact(value: int) -> FacEstimate:
        return FacEstimate(float(value), (float(value), float(value)), confidence, 0, True,
                           bound, size)

    if box is None:
        return exact(0)
    if g_arr.shape[0] == 0:
        return exact(size)
    if not force_estimate and count_work(grid.points) <= COUNT_LIMITS["fast"]:
        return exact(count_fast(g_arr, h_arr, grid))

    looks = -(-max_samples // batch)
    alpha = (1.0 - confidence) / looks
    rng = np.random.default_rng(seed)
    axes = [ax[first:last + 1] for ax, (first, last) in zip(grid.axes, box, strict=True)]
    n = hits = 0
    while True:
        k = min(batch, max_samples - n)
        u = np.empty((k, grid.ndim))
        for j, ax in enumerate(axes):
            u[:, j] = ax[rng.integers(0, ax.size, size=k)]
        hits += int(np.count_nonzero(feasible_points(g_arr, h_arr, u)))
        n += k
        lo_q, hi_q = _clopper_pearson(hits, n, alpha)
        low = min(max(lo_q * bound, 0.0), float(bound))
        high = min(max(hi_q * bound, low), float(bound))
        est = min(max(hits / n * bound, low), high)
        result = FacEstimate(float(est), (float(low), float(high)), confidence, n, False,
                             bound, size)
        if result.half_width <= half_width or n >= max_samples:
            return result
