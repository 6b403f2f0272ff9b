r"""Terrains :math:`z = g(x, y)` in the world frame W (x east, y north, z up; metres).

Every terrain evaluates its *jet*: the height and all partial derivatives up to order 3, in
:data:`JET_ORDER`. The posture solver (paper eq. 3, 8-15) differentiates twice through the
terrain, hence the third derivatives.

Three families:

- :class:`Plane` -- a tilted plane (``Plane(slope, direction, height)``),
- :class:`Sinusoid` -- the paper's terrain of section 6, :math:`A \sin(a x) + B \cos(b y)`,
- :class:`ElevationMap` -- a gridded elevation map interpolated by a quintic spline (C4).

:func:`parse_terrain` turns a spec string (the CLI/config surface, angles in degrees) into a
terrain; every terrain's :attr:`Terrain.spec` parses back into an equal terrain.
"""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mm_fac.errors import OutOfMapError, TerrainError

__all__ = [
    "JET_ORDER",
    "JACKSBORO_DEFAULT_CELL",
    "ElevationMap",
    "Plane",
    "Sinusoid",
    "Terrain",
    "parse_terrain",
    "spec_or_none",
]

#: Order of the last axis of :meth:`Terrain.jet`: ``g`` then its partial derivatives.
JET_ORDER = ("g", "gx", "gy", "gxx", "gxy", "gyy", "gxxx", "gxxy", "gxyy", "gyyy")
#: (number of x-derivatives, number of y-derivatives) of each jet component.
JET_DERIVATIVES = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3))

#: Default horizontal size of one Jacksboro DEM cell after rescaling, in [m]. The full map is
#: then 40.2 m x 34.3 m, the 1.2 m robot spans 12 cells and the fault's ridges are a few metres.
JACKSBORO_DEFAULT_CELL = 0.1
_JACKSBORO_FILE = "jacksboro_fault_dem.npz"
_EARTH_RADIUS = 6_371_000.0  # [m], spherical model, only to convert arc-seconds to metres

_SPEC_FORMS = (
    "'flat', 'plane:slope_deg=S[,dir_deg=D][,height=H]', 'sinusoid:A=..,a=..,B=..,b=..', "
    "'dem:PATH[,spacing=DX[;DY]][,zscale=K]', "
    "'dem:jacksboro[,cell=C][,zscale=K][,rows=R0:R1][,cols=C0:C1]'"
)


def _num(value: float) -> str:
    """Format a float for a spec string: 12 significant digits, stable under re-parsing."""
    return f"{float(value):.12g}"


def _broadcast_xy(x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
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
        xa, ya = _broadcast_xy(x, y)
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
            f"plane:slope_deg={_num(math.degrees(self.slope))},"
            f"dir_deg={_num(math.degrees(self.direction))},height={_num(self.height0)}"
        )

    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and derivatives to order 3 (see :meth:`Terrain.jet`); all beyond 1 are 0."""
        xa, ya = _broadcast_xy(x, y)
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
        return f"sinusoid:A={_num(self.A)},a={_num(self.a)},B={_num(self.B)},b={_num(self.b)}"

    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and derivatives to order 3 in closed form (see :meth:`Terrain.jet`)."""
        xa, ya = _broadcast_xy(x, y)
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


class ElevationMap(Terrain):
    """A gridded elevation map interpolated by a quintic spline (C4, exact at the nodes).

    ``heights[iy, ix]`` is the height at ``x = origin[0] + ix * spacing[0]``,
    ``y = origin[1] + iy * spacing[1]`` (rows = y, as in an image with its origin at the lower
    left). The interpolant is :class:`scipy.interpolate.RectBivariateSpline` with
    ``kx = ky = 5`` and ``s = 0``; its derivatives exist up to order 4 in each variable, so the
    third-order jet is continuous. The map covers ``[origin, origin + (n - 1) * spacing]`` on
    each axis; queries outside raise :class:`OutOfMapError`.

    Parameters
    ----------
    heights
        2-D array of heights in [m], at least 6 x 6, all finite.
    spacing
        Grid step ``(dx, dy)`` in [m], or one number for both; positive.
    origin
        World position ``(x, y)`` in [m] of ``heights[0, 0]``.
    source_spec
        Spec string this map was loaded from (set by the loaders); ``None`` for an in-memory
        map, whose :attr:`spec` then raises.
    """

    DEGREE = 5

    def __init__(
        self,
        heights: ArrayLike,
        spacing: float | Sequence[float] = 1.0,
        origin: Sequence[float] = (0.0, 0.0),
        source_spec: str | None = None,
    ):
        h = np.array(heights, dtype=float)
        if h.ndim != 2:
            raise TerrainError(f"ElevationMap heights must be a 2-D array, got shape {h.shape}")
        need = self.DEGREE + 1
        for axis, name in ((0, "y (rows)"), (1, "x (columns)")):
            if h.shape[axis] < need:
                raise TerrainError(
                    f"ElevationMap grid has {h.shape[axis]} points along {name}; a quintic "
                    f"spline needs at least {need} (shape {h.shape})"
                )
        bad = ~np.isfinite(h)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise TerrainError(
                f"ElevationMap heights has {int(bad.sum())} NaN/inf cell(s), first at "
                f"(row, col) = ({int(r)}, {int(c)})"
            )
        sp = np.broadcast_to(np.asarray(spacing, dtype=float), (2,)).copy()
        if not (np.all(np.isfinite(sp)) and np.all(sp > 0)):
            raise TerrainError(f"ElevationMap spacing must be positive and finite, got {sp}")
        org = np.asarray(origin, dtype=float)
        if org.shape != (2,) or not np.all(np.isfinite(org)):
            raise TerrainError(f"ElevationMap origin must be finite (x, y), got {origin!r}")
        h.setflags(write=False)
        self.heights = h
        self.spacing = (float(sp[0]), float(sp[1]))
        self.origin = (float(org[0]), float(org[1]))
        ny, nx = h.shape
        self._xs = self.origin[0] + np.arange(nx) * self.spacing[0]
        self._ys = self.origin[1] + np.arange(ny) * self.spacing[1]
        self._bounds = (
            float(self._xs[0]),
            float(self._xs[-1]),
            float(self._ys[0]),
            float(self._ys[-1]),
        )
        # First spline variable is y (rows), second is x (columns).
        from scipy.interpolate import RectBivariateSpline  # only elevation maps need scipy

        self._spline = RectBivariateSpline(
            self._ys, self._xs, h, kx=self.DEGREE, ky=self.DEGREE, s=0
        )
        self._source_spec = source_spec

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(ny, nx)`` (rows = y)."""
        return self.heights.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Grid extent ``(xmin, xmax, ymin, ymax)`` in [m]."""
        return self._bounds

    @property
    def spec(self) -> str:
        """Spec string of the loader call that made this map.

        Raises
        ------
        TerrainError
            For a map built from an in-memory array (save it as ``.npz`` and load it with
            ``dem:PATH`` to get a spec).
        """
        if self._source_spec is None:
            raise TerrainError(
                "this ElevationMap was built from an in-memory array and has no spec; save it "
                "with numpy.savez(path, heights=..., spacing=..., origin=...) and use 'dem:PATH'"
            )
        return self._source_spec

    def jet(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Height and spline derivatives to order 3 (see :meth:`Terrain.jet`)."""
        self.check_inside(x, y)
        xa, ya = _broadcast_xy(x, y)
        xmin, xmax, ymin, ymax = self._bounds
        xf = np.clip(xa.ravel(), xmin, xmax)
        yf = np.clip(ya.ravel(), ymin, ymax)
        out = np.empty((xf.size, 10))
        for k, (nx_, ny_) in enumerate(JET_DERIVATIVES):
            out[:, k] = self._spline.ev(yf, xf, dx=ny_, dy=nx_)
        return out.reshape(xa.shape + (10,))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ElevationMap):
            return NotImplemented
        return (
            self.spacing == other.spacing
            and self.origin == other.origin
            and self.heights.shape == other.heights.shape
            and bool(np.array_equal(self.heights, other.heights))
        )

    def __hash__(self) -> int:
        return hash((self.heights.shape, self.spacing, self.origin))

    def __repr__(self) -> str:
        xmin, xmax, ymin, ymax = self._bounds
        src = f", spec={self._source_spec!r}" if self._source_spec else ""
        return (
            f"ElevationMap(shape={self.shape}, spacing={self.spacing}, x=[{xmin:.4g}, "
            f"{xmax:.4g}] m, y=[{ymin:.4g}, {ymax:.4g}] m, z=[{self.heights.min():.4g}, "
            f"{self.heights.max():.4g}] m{src})"
        )

    # ------------------------------------------------------------------ loaders
    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        spacing: float | Sequence[float] | None = None,
        zscale: float = 1.0,
        origin: Sequence[float] | None = None,
    ) -> ElevationMap:
        """Load a map from ``.npz`` or ``.npy``.

        Parameters
        ----------
        path
            ``.npz`` with key ``heights`` or ``elevation`` (rows = y), optionally ``spacing``
            (one or two numbers) or ``dx``/``dy``, and ``origin``; or ``.npy`` holding the
            heights alone (then ``spacing`` is required).
        spacing
            Grid step in [m]; overrides the file's.
        zscale
            Factor applied to the heights [-].
        origin
            Position of ``heights[0, 0]`` in [m]; overrides the file's, default ``(0, 0)``.
        """
        p = os.fspath(path)
        if not os.path.exists(p):
            raise TerrainError(f"elevation map file {p!r} does not exist")
        file_spacing = None
        file_origin = None
        ext = os.path.splitext(p)[1].lower()
        if ext == ".npz":
            with np.load(p) as data:
                keys = set(data.files)
                key = next((k for k in ("heights", "elevation") if k in keys), None)
                if key is None:
                    raise TerrainError(
                        f"{p!r} has keys {sorted(keys)}; expected 'heights' or 'elevation'"
                    )
                heights = np.asarray(data[key], dtype=float)
                if "spacing" in keys:
                    file_spacing = np.asarray(data["spacing"], dtype=float)
                elif "dx" in keys:
                    dx = float(data["dx"])
                    file_spacing = np.array([dx, float(data["dy"]) if "dy" in keys else dx])
                if "origin" in keys:
                    file_origin = np.asarray(data["origin"], dtype=float)
        elif ext == ".npy":
            heights = np.load(p).astype(float)
        else:
            raise TerrainError(f"elevation map {p!r}: unknown extension {ext!r}; use .npz or .npy")
        sp = spacing if spacing is not None else file_spacing
        if sp is None:
            raise TerrainError(f"elevation map {p!r} has no spacing; pass spacing= (m)")
        org = origin if origin is not None else file_origin
        org = (0.0, 0.0) if org is None else org
        zscale = float(zscale)
        spec = f"dem:{p}"
        if spacing is not None:
            s2 = np.broadcast_to(np.asarray(spacing, dtype=float), (2,))
            spec += f",spacing={_num(s2[0])};{_num(s2[1])}"
        if zscale != 1.0:
            spec += f",zscale={_num(zscale)}"
        if origin is not None:
            spec += f",origin={_num(origin[0])};{_num(origin[1])}"
        return cls(heights * zscale, sp, org, source_spec=spec)

    @classmethod
    def from_jacksboro(
        cls,
        cell_size: float = JACKSBORO_DEFAULT_CELL,
        vertical_scale: float | None = None,
        crop: tuple[slice, slice] | None = None,
    ) -> ElevationMap:
        """Load matplotlib's Jacksboro fault DEM rescaled to robot size.

        The file (``matplotlib.cbook.get_sample_data('jacksboro_fault_dem.npz')``) holds
        344 x 403 cells of 3 arc-seconds (about 74.4 m east-west x 92.7 m north-south),
        heights 236-1076 m, first row north. The map is flipped so that rows grow northward
        (row = y), its minimum height is subtracted (z starts at 0), cells become squares of
        ``cell_size`` metres, and heights are multiplied by ``vertical_scale``.

        Parameters
        ----------
        cell_size
            Horizontal size of one cell after rescaling, in [m].
        vertical_scale
            Height factor [-]. ``None`` (default) keeps the real slopes:
            ``cell_size / sqrt(dx_m * dy_m)`` with the real cell sizes (83.0 m geometric mean;
            x-slopes then come out 0.90 x and y-slopes 1.12 x the real ones, since real cells are
            not square). Slopes do not depend on ``cell_size`` then: the steepest spline
            slope is 57 deg (at the southern edge), the steepest cell-to-cell step 47 deg,
            99.9 % of the map is below 35 deg and the median is 15 deg.
        crop
            ``(row_slice, col_slice)`` into the flipped map (row 0 = south) for a smaller map;
            the crop's first cell sits at the origin.
        """
        from matplotlib import cbook  # loader only; matplotlib is a project dependency

        cell_size = float(cell_size)
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise TerrainError(f"jacksboro cell_size must be positive, got {cell_size} m")
        with cbook.get_sample_data(_JACKSBORO_FILE) as data:  # type: ignore[attr-defined]
            elevation = np.asarray(data["elevation"], dtype=float)
            d_lat = float(data["dy"])
            d_lon = float(data["dx"])
            lat_mid = 0.5 * (float(data["ymin"]) + float(data["ymax"]))
        dy_m = math.radians(d_lat) * _EARTH_RADIUS
        dx_m = math.radians(d_lon) * _EARTH_RADIUS * math.cos(math.radians(lat_mid))
        zs = cell_size / math.sqrt(dx_m * dy_m) if vertical_scale is None else vertical_scale
        zs = float(zs)
        if not (math.isfinite(zs) and zs > 0):
            raise TerrainError(f"jacksboro vertical_scale must be positive, got {zs}")
        h = elevation[::-1]
        spec = f"dem:jacksboro,cell={_num(cell_size)}"
        if vertical_scale is not None:
            spec += f",zscale={_num(zs)}"
        if crop is not None:
            rows, cols = crop
            if rows.step not in (None, 1) or cols.step not in (None, 1):
                raise TerrainError(f"jacksboro crop must use unit-step slices, got {crop!r}")
            r0, r1, _ = rows.indices(elevation.shape[0])
            c0, c1, _ = cols.indices(elevation.shape[1])
            h = h[r0:r1, c0:c1]
            spec += f",rows={r0}:{r1},cols={c0}:{c1}"
        h = (h - h.min()) * zs
        return cls(h, cell_size, (0.0, 0.0), source_spec=spec)


# ---------------------------------------------------------------------- spec parsing
def _spec_error(spec: str, problem: str) -> TerrainError:
    return TerrainError(f"bad terrain spec {spec!r}: {problem}; accepted forms: {_SPEC_FORMS}")


def _parse_fields(spec: str, body: str, allowed: Sequence[str]) -> dict[str, str]:
    """Split ``k=v,k=v`` into a dict, rejecting unknown, duplicate and malformed keys."""
    fields: dict[str, str] = {}
    for item in body.split(",") if body.strip() else []:
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise _spec_error(spec, f"item {item!r} is not key=value")
        if key not in allowed:
            raise _spec_error(spec, f"unknown key {key!r} (allowed: {', '.join(allowed)})")
        if key in fields:
            raise _spec_error(spec, f"key {key!r} given twice")
        fields[key] = value
    return fields


def _float(spec: str, key: str, value: str) -> float:
    try:
        v = float(value)
    except ValueError:
        raise _spec_error(spec, f"{key}={value!r} is not a number") from None
    if not math.isfinite(v):
        raise _spec_error(spec, f"{key}={value!r} is not finite")
    return v


def _pair(spec: str, key: str, value: str) -> tuple[float, float]:
    parts = value.split(";")
    if len(parts) not in (1, 2):
        raise _spec_error(spec, f"{key}={value!r} must be one number or 'X;Y'")
    nums = [_float(spec, key, p) for p in parts]
    return (nums[0], nums[-1])


def _slice(spec: str, key: str, value: str) -> slice:
    lo, sep, hi = value.partition(":")
    try:
        if not sep:
            raise ValueError
        return slice(int(lo), int(hi))
    except ValueError:
        raise _spec_error(spec, f"{key}={value!r} is not START:STOP (integers)") from None


def spec_or_none(terrain: Terrain) -> str | None:
    """``terrain.spec``, or ``None`` for a terrain without one (an in-memory elevation map)."""
    try:
        return terrain.spec
    except TerrainError:
        return None


def parse_terrain(spec: str) -> Terrain:
    """Build a terrain from a spec string (the CLI/config surface; angles in degrees).

    Accepted forms::

        flat                                     Plane(0, 0)
        plane:slope_deg=10,dir_deg=30,height=0   Plane(radians(10), radians(30), 0)
        sinusoid:A=0.3,a=0.5,B=0.3,b=0.5         Sinusoid(0.3, 0.5, 0.3, 0.5)
        dem:PATH[,spacing=DX[;DY]][,zscale=K][,origin=X;Y]   ElevationMap.from_file
        dem:jacksboro[,cell=C][,zscale=K][,rows=R0:R1][,cols=C0:C1]  ElevationMap.from_jacksboro

    ``PATH`` may not contain commas. Raises :class:`TerrainError` naming the spec, the bad
    key or value, and the accepted forms.
    """
    if not isinstance(spec, str):
        raise _spec_error(str(spec), f"expected a string, got {type(spec).__name__}")
    s = spec.strip()
    kind, _, body = s.partition(":")
    kind = kind.strip().lower()
    if kind == "flat":
        if body.strip():
            raise _spec_error(spec, "'flat' takes no parameters")
        return Plane(0.0, 0.0)
    if kind == "plane":
        f = _parse_fields(spec, body, ("slope_deg", "dir_deg", "height"))
        if "slope_deg" not in f:
            raise _spec_error(spec, "missing key 'slope_deg'")
        slope = _float(spec, "slope_deg", f["slope_deg"])
        if abs(slope) >= 90:
            raise _spec_error(spec, f"slope_deg={slope:g} is not in (-90, 90)")
        return Plane(
            math.radians(slope),
            math.radians(_float(spec, "dir_deg", f.get("dir_deg", "0"))),
            _float(spec, "height", f.get("height", "0")),
        )
    if kind == "sinusoid":
        keys = ("A", "a", "B", "b")
        f = _parse_fields(spec, body, keys)
        missing = [k for k in keys if k not in f]
        if missing:
            raise _spec_error(spec, f"missing key(s) {', '.join(repr(k) for k in missing)}")
        return Sinusoid(*(_float(spec, k, f[k]) for k in keys))
    if kind == "dem":
        path, _, rest = body.partition(",")
        path = path.strip()
        if not path or "=" in path:
            raise _spec_error(spec, "dem needs a PATH or 'jacksboro' before any key=value")
        if path.lower() == "jacksboro":
            f = _parse_fields(spec, rest, ("cell", "zscale", "rows", "cols"))
            cell = _float(spec, "cell", f.get("cell", repr(JACKSBORO_DEFAULT_CELL)))
            if cell <= 0:
                raise _spec_error(spec, f"cell={cell:g} must be positive")
            zscale = _float(spec, "zscale", f["zscale"]) if "zscale" in f else None
            if zscale is not None and zscale <= 0:
                raise _spec_error(spec, f"zscale={zscale:g} must be positive")
            crop = None
            if "rows" in f or "cols" in f:
                crop = (
                    _slice(spec, "rows", f["rows"]) if "rows" in f else slice(None),
                    _slice(spec, "cols", f["cols"]) if "cols" in f else slice(None),
                )
            return ElevationMap.from_jacksboro(cell, zscale, crop)
        f = _parse_fields(spec, rest, ("spacing", "zscale", "origin"))
        spacing = _pair(spec, "spacing", f["spacing"]) if "spacing" in f else None
        origin = _pair(spec, "origin", f["origin"]) if "origin" in f else None
        zscale = _float(spec, "zscale", f.get("zscale", "1"))
        return ElevationMap.from_file(path, spacing=spacing, zscale=zscale, origin=origin)
    raise _spec_error(spec, f"unknown terrain kind {kind!r}")
