"""Small 3-vector helpers, much faster than ``numpy.cross`` for the tiny arrays of one state."""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the FIRST axis: ``a``, ``b`` of shape (3,) or (3, k), broadcast."""
    a0, a1, a2 = a[0], a[1], a[2]
    b0, b1, b2 = b[0], b[1], b[2]
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of row vectors: ``a``, ``b`` of shape (n, 3) (or broadcastable)."""
    return cross(np.asarray(a).T, np.asarray(b).T).T
