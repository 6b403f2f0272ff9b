r"""Patch interpolation of a large grid: local quintic splines blended by a partition of unity.

The grid's cells are split along each axis into *cores* of ``P`` cells (borders at
``k P``, in cell units from the first node). Patch ``(kx, ky)`` is the interpolating quintic
spline (:class:`scipy.interpolate.RectBivariateSpline`, ``kx = ky = 5``, ``s = 0``) of the
nodes of its core widened by a halo of ``H`` cells on every side (clipped to the grid). Near
an inner border ``b = k P`` (within ``T`` cells, ``T < H``), the two neighbouring patches are
blended with the weights

.. math:: w_R(u) = S\left(\frac{u - b + T}{2 T}\right), \qquad w_L = 1 - w_R,

where :math:`S` is the degree-9 "smootherstep" polynomial (:math:`S(0) = 0`, :math:`S(1) = 1`,
its derivatives of order 1 to 4 zero at both ends), so the weights are C4. The 2-D
interpolant is :math:`f = \sum_{a, b} w_a(x) w_b(y) s_{ab}(x, y)` over the (at most) 2 x 2
patches around the point.

- **Exact at the nodes**: every patch with a non-zero weight at a node holds that node, its
  spline interpolates it, and the weights sum to 1.
- **Continuity**: each spline is C4 on its patch and the weights are C4, so ``f`` and all
  its partial derivatives up to total order 4 -- in particular the whole jet (order <= 3) --
  are continuous everywhere, across patch borders included. Fifth derivatives jump (as in
  a single quintic spline at its knots).

The derivatives of ``f`` come from Leibniz's rule with the weights' derivatives; each
patch's own jet from one pass over its B-spline basis (:mod:`mm_fac.world.bspline`).
"""

from __future__ import annotations

from collections import OrderedDict
from math import comb

import numpy as np
from numpy.typing import NDArray

from mm_fac.world.bspline import spline_jet
from mm_fac.world.terrain import JET_DERIVATIVES

__all__ = ["PatchSplines", "smootherstep"]

#: Index in the jet of the derivative with (x-order, y-order).
_JET_INDEX = {d: k for k, d in enumerate(JET_DERIVATIVES)}
# Coefficients (highest power first) of the degree-9 smootherstep, C4 at 0 and 1.
_S_COEFFS = np.zeros(10)
for _n in range(5):
    _S_COEFFS[9 - (5 + _n)] = comb(4 + _n, _n) * comb(9, 4 - _n) * (-1) ** _n
_S_DERIVS = [np.polyder(_S_COEFFS, m) if m else _S_COEFFS for m in range(4)]


def smootherstep(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """``S(s)`` and its derivatives of order 1..3 on ``[0, 1]`` (clipped), shape ``(4, ...)``.

    Outside ``(0, 1)`` the value is 0 or 1 and every derivative is 0.
    """
    sc = np.clip(s, 0.0, 1.0)
    out = np.stack([np.polyval(c, sc) for c in _S_DERIVS])
    out[1:, (s <= 0) | (s >= 1)] = 0.0
    return out


class PatchSplines:
    """Lazily built, LRU-cached quintic patches of a grid, blended by a C4 partition of unity.

    Parameters
    ----------
    values
        Grid values ``values[iy, ix]``, all finite (placeholders where unknown).
    xs, ys
        Node coordinates in [m] (regular).
    core
        Core size ``P`` in cells; a grid of at most ``core`` cells along an axis is one patch
        along it.
    halo
        Halo ``H`` in cells on every side of a core.
    blend
        Half width ``T`` in cells of the blending zone around an inner border, ``T < H``.
    cache
        Number of patch splines kept (least recently used dropped).
    """

    DEGREE = 5

    def __init__(self, values: NDArray[np.float64], xs: NDArray[np.float64],
                 ys: NDArray[np.float64], core: int = 64, halo: int = 12, blend: int = 4,
                 cache: int = 1024):
        if not 0 < blend < halo:
            raise ValueError(f"need 0 < blend < halo, got blend={blend}, halo={halo}")
        self.values, self.xs, self.ys = values, xs, ys
        self.core, self.halo, self.blend, self.cache_size = int(core), int(halo), int(blend), cache
        ny, nx = values.shape
        self.counts = (max(1, -(-(nx - 1) // self.core)), max(1, -(-(ny - 1) // self.core)))
        self._cache: OrderedDict[tuple[int, int], object] = OrderedDict()

    def _extent(self, k: int, axis: int) -> tuple[int, int]:
        """First and last node of patch ``k`` along ``axis`` (0 = x, 1 = y)."""
        n = self.values.shape[1 - axis]
        if self.counts[axis] == 1:
            return 0, n - 1
        lo = max(0, k * self.core - self.halo)
        hi = min(n - 1, (k + 1) * self.core + self.halo)
        if hi - lo < self.DEGREE:  # a short last patch: widen it leftwards
            lo = max(0, hi - self.DEGREE)
        return lo, hi

    def patch(self, kx: int, ky: int) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                               NDArray[np.float64]]:
        """Patch ``(kx, ky)``'s spline as ``(ty, tx, coeffs)`` (built on first use, cached).

        The interpolating quintic of :class:`scipy.interpolate.RectBivariateSpline` (FITPACK),
        kept as its knots in y and x and its coefficients ``(ty.size - 6, tx.size - 6)``,
        evaluated by :func:`mm_fac.world.bspline.spline_jet`.
        """
        key = (kx, ky)
        spline = self._cache.get(key)
        if spline is not None:
            self._cache.move_to_end(key)
            return spline
        from scipy.interpolate import RectBivariateSpline

        x0, x1 = self._extent(kx, 0)
        y0, y1 = self._extent(ky, 1)
        fitted = RectBivariateSpline(self.ys[y0:y1 + 1], self.xs[x0:x1 + 1],
                                     self.values[y0:y1 + 1, x0:x1 + 1],
                                     kx=self.DEGREE, ky=self.DEGREE, s=0)
        ty, tx, flat = fitted.tck
        spline = (np.ascontiguousarray(ty), np.ascontiguousarray(tx),
                  np.ascontiguousarray(flat.reshape(ty.size - self.DEGREE - 1,
                                                    tx.size - self.DEGREE - 1)))
        self._cache[key] = spline
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return spline

    def _weights(self, u: NDArray[np.float64], axis: int):
        """Left/right patch indices and their weights' derivatives 0..3 (in 1/m^m)."""
        count, p, t = self.counts[axis], self.core, self.blend
        step = float(self.xs[1] - self.xs[0]) if axis == 0 else float(self.ys[1] - self.ys[0])
        if count == 1:
            k = np.zeros(u.shape, dtype=int)
            w = np.zeros((4,) + u.shape)
            w[0] = 1.0
            return k, k, np.zeros_like(w), w
        border = np.rint(u / p).astype(int)
        right = np.clip(border, 0, count - 1)
        left = np.clip(border - 1, 0, count - 1)
        s = (u - border * p + t) / (2.0 * t)
        wr = smootherstep(s)
        for m in range(1, 4):
            wr[m] /= (2.0 * t * step) ** m
        same = left == right
        wr[0, same] = 1.0
        wr[1:, same] = 0.0
        wl = -wr
        wl[0] += 1.0
        return left, right, wl, wr

    def jet(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Jet (:data:`JET_ORDER`) at the flat point arrays ``x``, ``y`` inside the grid."""
        if self.counts == (1, 1):  # one patch: weights 1, no blending
            return spline_jet(*self.patch(0, 0), self.DEGREE, x, y)
        u = (x - self.xs[0]) / (self.xs[1] - self.xs[0])
        v = (y - self.ys[0]) / (self.ys[1] - self.ys[0])
        lx, rx, wlx, wrx = self._weights(u, 0)
        ly, ry, wly, wry = self._weights(v, 1)
        out = np.zeros((x.size, 10))
        for kx, wx in ((lx, wlx), (rx, wrx)):
            for ky, wy in ((ly, wly), (ry, wry)):
                active = (wx[0] != 0) & (wy[0] != 0)
                if not active.any():
                    continue
                idx = np.flatnonzero(active)
                keys = kx[idx] * self.counts[1] + ky[idx]
                local = np.empty((idx.size, 10))
                order = np.argsort(keys, kind="stable")
                starts = np.flatnonzero(np.diff(keys[order], prepend=-1))
                for mine in np.split(order, starts[1:]):
                    key = int(keys[mine[0]])
                    sel = idx[mine]
                    spline = self.patch(key // self.counts[1], key % self.counts[1])
                    local[mine] = spline_jet(*spline, self.DEGREE, x[sel], y[sel])
                _leibniz(out, idx, local, wx[:, idx], wy[:, idx])
        return out


def _leibniz(out: NDArray[np.float64], sel: NDArray[np.intp], local: NDArray[np.float64],
             wx: NDArray[np.float64], wy: NDArray[np.float64]) -> None:
    """Add the jet of ``wx(x) wy(y) s(x, y)`` at the points ``sel`` to ``out``."""
    for c, (i, j) in enumerate(JET_DERIVATIVES):
        acc = np.zeros(sel.size)
        for p in range(i + 1):
            for q in range(j + 1):
                acc += (comb(i, p) * comb(j, q) * wx[i - p] * wy[j - q]
                        * local[:, _JET_INDEX[(p, q)]])
        out[sel, c] += acc
