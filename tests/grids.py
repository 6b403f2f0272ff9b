"""Helpers shared by the counting and estimating tests (not a test module)."""

from __future__ import annotations

import numpy as np

from mm_fac.fac import AccelerationGrid


def uniform_grid(d: int, n: int, lo: float = -5.0, hi: float = 5.0) -> AccelerationGrid:
    """``d`` axes of ``n`` points each on ``[lo, hi]``, named ``a0, a1, ...``."""
    return AccelerationGrid((lo,) * d, (hi,) * d, (n,) * d, tuple(f"a{i}" for i in range(d)))


def reference_mask(G, h, grid):  # noqa: N803
    """Full-grid feasibility by the reference expression, built independently of
    ``count_brute``'s chunking and of any estimator: ``s = G[k, 0] u0 + ...`` left to right."""
    mesh = np.meshgrid(*grid.axes, indexing="ij")
    ok = np.ones(mesh[0].shape, dtype=bool)
    for k in range(len(h)):
        s = G[k, 0] * mesh[0]
        for j in range(1, grid.ndim):
            s = s + G[k, j] * mesh[j]
        ok &= s <= h[k]
    return ok
