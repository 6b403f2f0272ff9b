r"""The jet of a tensor-product B-spline surface in one pass (compiled with numba).

A surface ``f(x, y) = sum_{a, b} C[a, b] N_a(y) M_b(x)`` of degree ``p`` in each variable, with
knot vectors ``ty`` (the ``N_a``) and ``tx`` (the ``M_b``), as
:class:`scipy.interpolate.RectBivariateSpline` stores it (``tck`` of a spline fitted to
``(ys, xs, values[iy, ix])``). At a point only ``(p + 1)^2`` coefficients matter; the basis
functions and their derivatives up to order 3 in each variable come from one recursion
(Piegl & Tiller, *The NURBS Book*, algorithm A2.3), so the ten derivatives of the jet
(:data:`mm_fac.world.terrain.JET_DERIVATIVES`) cost one evaluation instead of ten calls of
FITPACK's ``parder``:

.. math:: \partial_x^i \partial_y^j f = \sum_{a, b} C[a, b] \, N_a^{(j)}(y) \, M_b^{(i)}(x).

``tests/test_elevation_map.py`` checks it against FITPACK's own evaluation (``ev``), an
independent implementation, at random points, knots and the map's edges.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mm_fac.fac.kernels import cached_njit, compile_lock
from mm_fac.world.terrain import JET_DERIVATIVES

__all__ = ["DERIVATIVE_ORDER", "spline_jet"]

DERIVATIVE_ORDER = 3
"""Highest derivative order in each variable that :func:`spline_jet` evaluates."""

_ORDERS = np.array(JET_DERIVATIVES, dtype=np.int64)  # (10, 2): x-order, y-order
_compiled = [False]


@cached_njit()
def _span(knots, degree, u):
    """Index ``l`` with ``knots[l] <= u < knots[l + 1]`` (the last span at the right end)."""
    n = knots.size - degree - 1
    if u >= knots[n]:
        return n - 1
    if u <= knots[degree]:
        return degree
    low, high = degree, n
    mid = (low + high) // 2
    while u < knots[mid] or u >= knots[mid + 1]:
        if u < knots[mid]:
            high = mid
        else:
            low = mid
        mid = (low + high) // 2
    return mid


@cached_njit()
def _basis(knots, degree, span, u, order, ndu, a, left, right, ders):
    """``ders[k, j]``: the ``k``-th derivative (``k <= order``) of basis ``span - degree + j``."""
    p = degree
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = 0.0
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    for j in range(p + 1):
        ders[0, j] = ndu[j, p]
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, order + 1):
            d = 0.0
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d += a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d += a[s2, k] * ndu[r, pk]
            ders[k, r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for k in range(1, order + 1):
        for j in range(p + 1):
            ders[k, j] *= factor
        factor *= p - k


@cached_njit()
def _jet(ty, tx, coeffs, degree, order, y, x, orders, out):
    """``out[q, c]``: derivative ``orders[c]`` (x-order, y-order) at point ``q``."""
    p = degree
    ndu = np.empty((p + 1, p + 1))
    a = np.empty((2, p + 1))
    left = np.empty(p + 1)
    right = np.empty(p + 1)
    by = np.zeros((order + 1, p + 1))
    bx = np.zeros((order + 1, p + 1))
    partial = np.empty((order + 1, p + 1))
    for q in range(x.size):
        sy = _span(ty, p, y[q])
        sx = _span(tx, p, x[q])
        _basis(ty, p, sy, y[q], order, ndu, a, left, right, by)
        _basis(tx, p, sx, x[q], order, ndu, a, left, right, bx)
        for j in range(order + 1):  # partial[j, b] = sum_a N_a^(j)(y) C[a, b]
            for b in range(p + 1):
                acc = 0.0
                for i in range(p + 1):
                    acc += by[j, i] * coeffs[sy - p + i, sx - p + b]
                partial[j, b] = acc
        for c in range(orders.shape[0]):
            ix, iy = orders[c, 0], orders[c, 1]
            acc = 0.0
            for b in range(p + 1):
                acc += partial[iy, b] * bx[ix, b]
            out[q, c] = acc


def spline_jet(ty: NDArray[np.float64], tx: NDArray[np.float64], coeffs: NDArray[np.float64],
               degree: int, x: NDArray[np.float64], y: NDArray[np.float64]
               ) -> NDArray[np.float64]:
    """The jet ``(K, 10)`` (:data:`~mm_fac.world.terrain.JET_DERIVATIVES` order) at ``(x, y)``.

    ``ty``, ``tx``: the knots in y and x; ``coeffs``: ``(ty.size - degree - 1, tx.size -
    degree - 1)``; ``x``, ``y``: flat point arrays [m] within the knots' range (outside it the
    end spans' polynomials are continued). Derivatives in m^-(i + j) of the surface's unit.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    out = np.empty((x.size, len(JET_DERIVATIVES)))
    if _compiled[0]:
        _jet(ty, tx, coeffs, int(degree), DERIVATIVE_ORDER, y, x, _ORDERS, out)
        return out
    with compile_lock():  # the process's first call compiles or loads the cache, one at a time
        _jet(ty, tx, coeffs, int(degree), DERIVATIVE_ORDER, y, x, _ORDERS, out)
    _compiled[0] = True
    return out
