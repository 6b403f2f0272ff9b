r"""The certified bounding box of a polytope's feasible grid points: an exact upper bound on FAC.

One LP per axis direction (``scipy.optimize.linprog(method="highs")``) bounds each coordinate
over ``{u in the grid's box : G u <= h + delta}``, ``delta`` covering the rounding error of the
reference sums. The LP's solution is not trusted: each bound is recomputed from its dual
multipliers by weak duality and widened against the float error of that evaluation (see
:mod:`mm_fac.fac.estimate` for the argument). The grid points inside the box are a superset of
the feasible grid points.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mm_fac.fac.grid import AccelerationGrid, check_problem

__all__ = ["box_size", "count_upper_bound", "feasible_box"]

_EPS = 2.0**-52  # float64 machine epsilon (twice the unit roundoff)
_TINY = 1e-300  # absolute slack for underflowed products
_WIDEN = 1e-9  # relative widening of each certified LP bound


def _relaxed_h(g_arr: np.ndarray, h_arr: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """``h + delta``: every grid point the reference accepts satisfies ``G u <= h + delta``.

    The reference sum of ``d`` products differs from the real ``G[k] . u`` by at most
    ``gamma_d * sum_j |G[k, j]| |u_j|`` (``gamma_d = d u / (1 - d u)``, ``u = 2**-53``), and
    ``|u_j| <= bound[j]`` on the grid; ``4 d eps`` over-covers it, the ``|h|`` term covers
    the rounding of ``h + delta`` itself, ``_TINY`` underflow.
    """
    d = g_arr.shape[1]
    slack = 4.0 * d * _EPS * (np.abs(g_arr) @ bound) + 4.0 * _EPS * np.abs(h_arr) + _TINY
    return h_arr + slack


def _certified_min(c: np.ndarray, y: np.ndarray, g_arr: np.ndarray, h_rel: np.ndarray,
                   lo: np.ndarray, hi: np.ndarray) -> float:
    """A rigorous lower bound of ``c . u`` over ``{lo <= u <= hi, G u <= h_rel}``.

    Weak duality: for ``y >= 0`` and any such ``u``, ``c.u >= c.u + y.(G u - h_rel)
    = r.u - y.h_rel >= sum_j min(r_j lo_j, r_j hi_j) - y.h_rel``, ``r = c + G^T y``. Widened
    by ``_WIDEN`` times the magnitude of the terms, far above the float error of evaluating it
    (``~ (m + d) eps`` of that magnitude).
    """
    y = np.where(np.isfinite(y), np.maximum(y, 0.0), 0.0)
    r = c + g_arr.T @ y
    value = float(np.sum(np.minimum(r * lo, r * hi)) - y @ h_rel)
    mag = np.maximum(np.abs(lo), np.abs(hi))
    scale = float(np.abs(y) @ np.abs(h_rel) + (np.abs(c) + np.abs(g_arr).T @ y) @ mag)
    if not (np.isfinite(value) and np.isfinite(scale)):
        return -math.inf
    return value - _WIDEN * scale - _TINY


def _duals(res: Any, m: int) -> np.ndarray:
    """``y >= 0`` from a linprog result's inequality marginals (zeros if unavailable)."""
    marg = getattr(getattr(res, "ineqlin", None), "marginals", None)
    if marg is None or np.shape(marg) != (m,):
        return np.zeros(m)
    return -np.asarray(marg, dtype=float)  # minimisation: marginals <= 0


def _certified_infeasible(g_arr: np.ndarray, h_rel: np.ndarray, lo: np.ndarray,
                          hi: np.ndarray) -> bool:
    """True only if ``{lo <= u <= hi, G u <= h_rel}`` is empty, by a dual certificate.

    Phase 1: ``min t`` s.t. ``G u - t <= h_rel``, ``u`` in the box. Its duals ``y >= 0``
    certify emptiness when ``min over the box of (G^T y).u > y.h_rel`` (any feasible ``u``
    would give ``y.G u <= y.h_rel``).
    """
    from scipy.optimize import linprog

    m, d = g_arr.shape
    a_ub = np.hstack([g_arr, -np.ones((m, 1))])
    res = linprog(np.r_[np.zeros(d), 1.0], A_ub=a_ub, b_ub=h_rel,
                  bounds=[*zip(lo, hi, strict=True), (None, None)], method="highs")
    if res.status != 0:
        return False
    # a certified lower bound > 0 on the constant 0 over the polytope: the polytope is empty
    return _certified_min(np.zeros(d), _duals(res, m), g_arr, h_rel, lo, hi) > 0.0


def _box(g_arr: np.ndarray, h_arr: np.ndarray,
         grid: AccelerationGrid) -> tuple[tuple[int, int], ...] | None:
    """Certified index box ``((first_0, last_0), ...)`` of the feasible grid points, or None.

    The grid values lie in ``[lower, upper]`` exactly (``numpy.linspace`` starts at ``lower``,
    ends at ``upper`` and increases strictly), so a reference-feasible grid point is a point of
    the real polytope ``{lower <= u <= upper, G u <= h + delta}`` (:func:`_relaxed_h`); its
    coordinate ``j`` lies between the certified bounds of ``min u_j`` and ``max u_j``
    (:func:`_certified_min`), hence its index between ``first_j`` and ``last_j`` (exact float
    comparisons of the axis values with those bounds).
    """
    from scipy.optimize import linprog

    m, d = g_arr.shape
    lo = np.asarray(grid.lower, dtype=float)
    hi = np.asarray(grid.upper, dtype=float)
    full = tuple((0, n - 1) for n in grid.points)
    if m == 0:
        return full
    h_rel = _relaxed_h(g_arr, h_arr, np.maximum(np.abs(lo), np.abs(hi)))
    bounds = list(zip(lo, hi, strict=True))
    out = []
    for j, ax in enumerate(grid.axes):
        ends = []
        for sign in (1.0, -1.0):  # min u_j, then min -u_j (= -max u_j)
            c = np.zeros(d)
            c[j] = sign
            res = linprog(c, A_ub=g_arr, b_ub=h_rel, bounds=bounds, method="highs")
            if res.status == 2:  # infeasible: believe it only with a certificate
                if _certified_infeasible(g_arr, h_rel, lo, hi):
                    return None
                return full
            y = _duals(res, m) if res.status == 0 else np.zeros(m)
            ends.append(sign * _certified_min(c, y, g_arr, h_rel, lo, hi))
        first = int(np.searchsorted(ax, ends[0], side="left"))  # first value >= lower end
        last = int(np.searchsorted(ax, ends[1], side="right")) - 1  # last value <= upper end
        if first > last:
            return None
        out.append((first, last))
    return tuple(out)


def box_size(box: tuple[tuple[int, int], ...] | None) -> int:
    """Grid points in an index box of :func:`feasible_box` (inclusive ends; 0 for None)."""
    if box is None:
        return 0
    size = 1
    for first, last in box:
        size *= last - first + 1
    return size


def feasible_box(G: np.ndarray, h: np.ndarray,  # noqa: N803
                 grid: AccelerationGrid) -> tuple[tuple[int, int], ...] | None:
    """Index box holding every feasible grid point: ``((first_j, last_j), ...)`` or None.

    Every grid point the reference expression accepts has, on each axis ``j``, an index in
    ``[first_j, last_j]`` (inclusive); None means no grid point is feasible (certified). See
    the module docstring for why no feasible point can fall outside (a certified LP bound per
    axis direction on the polytope relaxed by the reference's rounding error).
    """
    g_arr, h_arr = check_problem(G, h, grid)
    return _box(g_arr, h_arr, grid)


def count_upper_bound(G: np.ndarray, h: np.ndarray,  # noqa: N803
                      grid: AccelerationGrid) -> int:
    """Exact upper bound on FAC: the number of grid points in :func:`feasible_box` (0 if None).

    ``2 d`` small LPs (a few ms each), whatever the grid size.
    """
    return box_size(feasible_box(G, h, grid))


