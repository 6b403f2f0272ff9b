r"""Terrains :math:`z = g(x, y)` in the world frame W (x east, y north, z up; metres).

Every terrain evaluates its *jet*: the height and all partial derivatives up to order 3, in
:data:`JET_ORDER`. The posture solver (paper eq. 3, 8-15) differentiates twice through the
terrain, hence the third derivatives.

Three families:

- :class:`Plane` -- a tilted plane (``Plane(slope, direction, height)``),
- :class:`Sinusoid` -- the paper's terrain of section 6, :math:`A \sin(a x) + B \cos(b y)`,
- :class:`ElevationMap` -- a gridded elevation map (NaN = unknown ground) interpolated by
  quintic splines (one, or lazily built patches blended C4 on a large map).

The elevation map lives in :mod:`mm_fac.world.elevation_map`;
:func:`mm_fac.world.spec.parse_terrain` turns a spec string (the CLI/config surface, angles in
degrees) into a terrain, and every terrain's :attr:`Terrain.spec` parses back into an equal terrain.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mm_fac.errors import OutOfMapError, TerrainError

__all__ = ["JET_DERIVATIVES", "JET_ORDER", "Plane", "Sinusoid", "Terrain", "broadcast_xy",
           "format_number"]

#: Order of the last axis of :meth:`Terrain.jet`: ``g`` then its partial derivatives.
JET_ORDER = ("g", "gx", "gy", "gxx", "gxy", "gyy", "gxxx", "gxxy", "gxyy", "gyyy")
#: (number of x-derivatives, number of y-derivatives) of each jet component.
JET_DERIVATIVES = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3))


def format_number(value: float) -> str:
    """Format a float for a spec string: 12 significant digits, stable under re-parsing."""
    return f"{float(value):.12g}"


def broadcast_xy(x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Broadcast the query coordinates ``x``, ``y`` [m] to float arrays of a common shape."""
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return xa, ya


class Terrain(ABC):
    """A terrain surface :math:`z = g(x, y)` in the world frame W, lengths in [m].

    Subclasses implement :meth:`jet` and :attr:`spec`; everything else derives from them.
    Every method is vectorised: ``x`` and ``y`` may be any broadcastable shapes, written
    ``...`` below.
    """

    @property
    @abstractmethod
    def spec(self) -> str:
        """Spec string that :func:`parse_terrain` turns back into an equal terrain."""

    @property
    def bounds(self) -> tuple[float, float, float, float] | None:
        """Extent ``(xmin, xmax, ymin, ymax)`` in [m] of the terrain, ``None`` if unbounded."""
        return None

    @abstractmethod
    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and partial derivatives up to order 3 at the points ``(x, y)`` [m].

        Parameters
        ----------
        x, y
            World coordinates in [m], broadcastable.

        Returns
        -------
        numpy.ndarray
            Shape ``(..., 10)`` in :data:`JET_ORDER`: ``g`` [m], first derivatives [-],
            second derivatives [1/m], third derivatives [1/m^2].

        Raises
        ------
        OutOfMapError
            If a point lies outside :attr:`bounds`.
        """

    def height(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height ``g(x, y)`` in [m], shape ``(...)``."""
        return self.jet(x, y)[..., 0]

    def known_height(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height [m] like :meth:`height`, NaN where it depends on unknown ground.

        For drawing: an elevation map's unknown cells give NaN instead of raising
        :class:`~mm_fac.errors.UnknownGroundError`; every other terrain is known everywhere.
        Off the map it raises like :meth:`height`.
        """
        return self.height(x, y)

    def gradient(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Gradient ``(dg/dx, dg/dy)`` [-], shape ``(..., 2)``."""
        return self.jet(x, y)[..., 1:3]

    def hessian(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Hessian ``[[gxx, gxy], [gxy, gyy]]`` in [1/m], shape ``(..., 2, 2)``."""
        j = self.jet(x, y)
        row0 = np.stack([j[..., 3], j[..., 4]], axis=-1)
        row1 = np.stack([j[..., 4], j[..., 5]], axis=-1)
        return np.stack([row0, row1], axis=-2)

    def normal(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        r"""Upward unit normal in W, shape ``(..., 3)``.

        .. math:: n = (-g_x, -g_y, 1) / \sqrt{1 + g_x^2 + g_y^2}

        This is the paper's eq. 17 with its sign fixed (the paper's normal points into the
        ground), so that :math:`n \cdot z > 0`.
        """
        j = self.jet(x, y)
        n = np.stack([-j[..., 1], -j[..., 2], np.ones_like(j[..., 0])], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def check_inside(self, x: ArrayLike, y: ArrayLike) -> None:
        """Raise :class:`OutOfMapError` for the first point (C order) outside :attr:`bounds`.

        Does nothing for an unbounded terrain. NaN coordinates count as outside a bounded map.
        """
        b = self.bounds
        if b is None:
            return
        xa, ya = broadcast_xy(x, y)
        xmin, xmax, ymin, ymax = b
        tol = 1e-9 * max(1.0, xmax - xmin, ymax - ymin)
        inside = (xa >= xmin - tol) & (xa <= xmax + tol) & (ya >= ymin - tol) & (ya <= ymax + tol)
        if not np.all(inside):
            k = int(np.argmin(inside.ravel()))
            raise OutOfMapError(xa.ravel()[k], ya.ravel()[k], b)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Terrain):
            return NotImplemented
        return type(self) is type(other) and self.spec == other.spec

    def __hash__(self) -> int:
        return hash(self.spec)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.spec!r})"


class Plane(Terrain):
    r"""A plane rising at angle ``slope`` toward the horizontal direction ``direction``.

    .. math:: g(x, y) = h + \tan(\text{slope}) (x \cos d + y \sin d)

    Facing ``direction`` the robot faces uphill (see mm_fac.conventions).

    Parameters
    ----------
    slope
        Inclination in [rad], ``|slope| < pi/2``.
    direction
        Uphill horizontal direction in [rad], counter-clockwise from W's x axis.
    height
        Height at the origin in [m].
    """

    def __init__(self, slope: float, direction: float = 0.0, height: float = 0.0):
        slope, direction, height = float(slope), float(direction), float(height)
        if not all(math.isfinite(v) for v in (slope, direction, height)):
            raise TerrainError(
                f"Plane needs finite slope, direction, height; got slope={slope}, "
                f"direction={direction}, height={height}"
            )
        if abs(slope) >= math.pi / 2:
            raise TerrainError(f"Plane slope={math.degrees(slope):.6g} deg is not in (-90, 90) deg")
        self.slope, self.direction, self.height0 = slope, direction, height
        self._t = math.tan(slope)

    @property
    def spec(self) -> str:
        """Spec string ``plane:slope_deg=..,dir_deg=..,height=..``."""
        return (
            f"plane:slope_deg={format_number(math.degrees(self.slope))},"
            f"dir_deg={format_number(math.degrees(self.direction))},height={format_number(self.height0)}"
        )

    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and derivatives to order 3 (see :meth:`Terrain.jet`); all beyond 1 are 0."""
        xa, ya = broadcast_xy(x, y)
        gx, gy = self._t * math.cos(self.direction), self._t * math.sin(self.direction)
        out = np.zeros(xa.shape + (10,))
        out[..., 0] = self.height0 + gx * xa + gy * ya
        out[..., 1] = gx
        out[..., 2] = gy
        return out


class Sinusoid(Terrain):
    r"""The paper's terrain of section 6.

    .. math:: g(x, y) = A \sin(a x) + B \cos(b y)

    Parameters
    ----------
    A, B
        Amplitudes in [m].
    a, b
        Angular wavenumbers in [rad/m].
    """

    def __init__(self, A: float, a: float, B: float, b: float):
        vals = tuple(float(v) for v in (A, a, B, b))
        if not all(math.isfinite(v) for v in vals):
            raise TerrainError(f"Sinusoid needs finite A, a, B, b; got {vals}")
        self.A, self.a, self.B, self.b = vals

    @property
    def spec(self) -> str:
        """Spec string ``sinusoid:A=..,a=..,B=..,b=..``."""
        A, a, B, b = (format_number(v) for v in (self.A, self.a, self.B, self.b))  # noqa: N806
        return f"sinusoid:A={A},a={a},B={B},b={b}"

    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and derivatives to order 3 in closed form (see :meth:`Terrain.jet`)."""
        xa, ya = broadcast_xy(x, y)
        A, a, B, b = self.A, self.a, self.B, self.b
        sx, cx = np.sin(a * xa), np.cos(a * xa)
        sy, cy = np.sin(b * ya), np.cos(b * ya)
        out = np.zeros(xa.shape + (10,))
        out[..., 0] = A * sx + B * cy
        out[..., 1] = A * a * cx
        out[..., 2] = -B * b * sy
        out[..., 3] = -A * a**2 * sx
        out[..., 5] = -B * b**2 * cy
        out[..., 6] = -A * a**3 * cx
        out[..., 9] = B * b**3 * sy
        return out


