"""The world a mission drives in and the map of it the robot has seen.

:class:`World` samples the true terrain (an analytic :class:`~mm_fac.world.terrain.Plane` or
:class:`~mm_fac.world.terrain.Sinusoid`, or an :class:`~mm_fac.ElevationMap`) on a regular
grid and applies *edits* at given times (a wall appearing mid-mission). :class:`SeenMap` is
what the robot knows: the same grid, NaN (unknown ground) where its sensor has not looked.

The sensor sees a disc of radius ``sensor_radius`` [m] around the chassis' ``(x, y)`` at every
pose it is revealed at (the mission reveals at every executed state). A cell (grid node) is
measured when it first enters the disc, as the world's height there plus Gaussian noise of
``sensor_noise`` [m] (seeded), and measured again whenever it is in view and the world under
it has changed since it was last measured (an edit); it is not re-measured otherwise, so the
noise of a cell does not flicker from pose to pose. With ``sensor_noise > 0`` the seen map
has a variance layer of ``sensor_noise ** 2`` [m^2] on seen cells (NaN elsewhere), for
``PlannerConfig.terrain_sigma``.

The whole history is kept compactly: the first measurement of every cell with its time
(``seen_time``, NaN never seen) and the later re-measurements as a log (time, cell, height),
so :meth:`SeenMap.heights_at` rebuilds the map as it was at any time.
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from mm_fac.errors import InputError, TrajectoryFileError
from mm_fac.files import atomic_open
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Terrain

__all__ = ["Edit", "SeenMap", "World", "grid_box"]

Edit = tuple[float, Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]]
"""A change of the world: ``(time [s], function(heights, xs, ys) -> heights)``.

``heights`` is the world's (ny, nx) grid [m] as it is just before the edit (read-only: return
a new array), ``xs`` (nx,) and ``ys`` (ny,) the grid's node coordinates [m]; NaN in the
result is ground that is not there (the sensor sees it unknown, a wheel cannot stand on it).
"""


def grid_box(terrain: Terrain, start: Sequence[float], goal: Sequence[float],
             margin: float) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` [m] the world's grid covers.

    A bounded terrain (an elevation map): its bounds. An unbounded one: the box around the
    start's and the goal's ``(x, y)`` grown by ``margin`` [m] on every side.
    """
    if terrain.bounds is not None:
        return tuple(float(b) for b in terrain.bounds)  # type: ignore[return-value]
    xs = (float(start[0]), float(goal[0]))
    ys = (float(start[1]), float(goal[1]))
    return (min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin)


class World:
    """The true ground of a mission: a terrain sampled on a grid, edited at given times.

    Parameters
    ----------
    terrain : Terrain
        The true terrain (its heights are sampled at the grid's nodes; an elevation map's
        unknown ground stays unknown, NaN).
    box : (xmin, xmax, ymin, ymax)
        The grid's extent [m] (:func:`grid_box`).
    spacing : float
        Grid step [m], > 0.
    edits : sequence of :data:`Edit`
        Changes applied when the mission's clock reaches their time, in time order.

    Until the first edit the robot moves on ``terrain`` itself (:attr:`terrain`); after one,
    on an :class:`~mm_fac.ElevationMap` of the edited grid.
    """

    def __init__(self, terrain: Terrain, box: Sequence[float], spacing: float = 0.1,
                 edits: Sequence[Edit] = ()):
        if not (isinstance(spacing, int | float) and math.isfinite(spacing) and spacing > 0):
            raise InputError(f"map spacing must be a number > 0 [m], got {spacing!r}")
        xmin, xmax, ymin, ymax = (float(b) for b in box)
        nx = int(math.floor((xmax - xmin) / spacing + 1e-9)) + 1
        ny = int(math.floor((ymax - ymin) / spacing + 1e-9)) + 1
        need = ElevationMap.DEGREE + 1
        if nx < need or ny < need:
            raise InputError(f"the mission's map of {nx} x {ny} cells at {spacing} m is too "
                             f"small: at least {need} a side")
        if nx * ny > 4_000_000:
            raise InputError(f"the mission's map of {nx} x {ny} cells at {spacing} m is too "
                             "large; give a coarser map spacing")
        self.spacing = float(spacing)
        self.xs = xmin + np.arange(nx) * self.spacing
        self.ys = ymin + np.arange(ny) * self.spacing
        gx, gy = np.meshgrid(self.xs, self.ys)
        if isinstance(terrain, ElevationMap):
            heights = terrain.known_height(gx, gy)
            heights = np.where(np.isnan(heights), np.nan, heights)
        else:
            heights = np.asarray(terrain.height(gx, gy), dtype=float)
        self.original = terrain
        self.heights = np.array(heights, dtype=float)
        self.heights.setflags(write=False)
        self._terrain: Terrain = terrain
        for k, edit in enumerate(edits):
            if not (isinstance(edit, tuple | list) and len(edit) == 2 and callable(edit[1])
                    and isinstance(edit[0], int | float) and math.isfinite(edit[0])
                    and edit[0] >= 0):
                raise InputError(f"edit {k} must be (time >= 0 [s], function(heights, xs, ys) "
                                 f"-> heights), got {edit!r}")
        self._edits = sorted(((float(t), f) for t, f in edits), key=lambda e: e[0])
        self.applied = 0
        """How many edits have been applied."""

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` of the grid."""
        return self.heights.shape  # type: ignore[return-value]

    @property
    def origin(self) -> tuple[float, float]:
        """``(x, y)`` [m] of node ``(0, 0)``."""
        return float(self.xs[0]), float(self.ys[0])

    @property
    def terrain(self) -> Terrain:
        """The ground the robot moves on now: the terrain, or the edited grid as a map."""
        return self._terrain

    @property
    def edited(self) -> bool:
        """Whether an edit has been applied."""
        return self.applied > 0

    def advance(self, time: float) -> bool:
        """Apply the edits due by ``time`` [s]; whether any was."""
        changed = False
        while self.applied < len(self._edits) and self._edits[self.applied][0] <= time:
            _, edit = self._edits[self.applied]
            new = np.array(edit(self.heights, self.xs, self.ys), dtype=float)
            if new.shape != self.shape:
                raise InputError(f"edit {self.applied} returned heights of shape {new.shape}, "
                                 f"the world's grid is {self.shape}")
            if np.isinf(new).any():
                raise InputError(f"edit {self.applied} returned infinite heights")
            new.setflags(write=False)
            self.heights = new
            self.applied += 1
            changed = True
        if changed:
            self._terrain = ElevationMap(self.heights, self.spacing, self.origin)
        return changed

    def final_terrain_heights(self) -> np.ndarray:
        """(ny, nx) the grid's heights [m] after every edit (this world left as it is)."""
        heights = self.heights
        for _, edit in self._edits[self.applied:]:
            heights = np.array(edit(heights, self.xs, self.ys), dtype=float)
        return heights

    def final_terrain(self) -> Terrain:
        """The ground as it is after every edit (the terrain itself without edits).

        Leaves this world as it was; the offline comparison plans on it.
        """
        if not self._edits:
            return self.original
        return ElevationMap(self.final_terrain_heights(), self.spacing, self.origin)


@dataclass
class _Log:
    time: list[float]
    cell: list[int]
    height: list[float]


class SeenMap:
    """What the robot's sensor has seen of a :class:`World`'s grid (see the module).

    Parameters
    ----------
    world : World
        The grid and the true heights the sensor measures.
    sensor_radius : float
        Radius [m] of the disc seen around each pose, > 0.
    sensor_noise : float
        Standard deviation [m] of the measured heights' Gaussian noise, >= 0.
    seed : int
        Seed of the noise.
    """

    def __init__(self, world: World, sensor_radius: float = 4.0, sensor_noise: float = 0.0,
                 seed: int = 0):
        if not (isinstance(sensor_radius, int | float) and math.isfinite(sensor_radius)
                and sensor_radius > 0):
            raise InputError(f"sensor_radius must be a number > 0 [m], got {sensor_radius!r}")
        if not (isinstance(sensor_noise, int | float) and math.isfinite(sensor_noise)
                and sensor_noise >= 0):
            raise InputError(f"sensor_noise must be a number >= 0 [m], got {sensor_noise!r}")
        self.world = world
        self.sensor_radius = float(sensor_radius)
        self.sensor_noise = float(sensor_noise)
        self.xs, self.ys, self.spacing = world.xs, world.ys, world.spacing
        shape = world.shape
        self.first = np.full(shape, np.nan)
        """(ny, nx) each cell's first measured height [m] (NaN: never seen, or no ground)."""
        self.seen_time = np.full(shape, np.nan)
        """(ny, nx) the time [s] each cell was first seen, NaN never."""
        self.current = np.full(shape, np.nan)
        """(ny, nx) the latest measurement of each cell [m]."""
        self._measured_truth = np.full(shape, np.nan)
        self._log = _Log([], [], [])
        self._rng = np.random.default_rng(seed)
        self._version = 0
        self._map: ElevationMap | None = None
        self._map_version = -1

    @property
    def seen(self) -> np.ndarray:
        """(ny, nx) bool: the cells seen so far."""
        return ~np.isnan(self.seen_time)

    def disc(self, x: float, y: float) -> tuple[slice, slice, np.ndarray]:
        """The rows, columns and (within them) the mask of the cells within the sensor's disc.

        A cell is within it when its node's distance to ``(x, y)`` [m] is at most
        :attr:`sensor_radius`.
        """
        r = self.sensor_radius
        s = self.spacing
        c0 = max(0, int(math.floor((x - r - self.xs[0]) / s)))
        c1 = min(self.xs.size, int(math.ceil((x + r - self.xs[0]) / s)) + 1)
        r0 = max(0, int(math.floor((y - r - self.ys[0]) / s)))
        r1 = min(self.ys.size, int(math.ceil((y + r - self.ys[0]) / s)) + 1)
        rows, cols = slice(r0, max(r0, r1)), slice(c0, max(c0, c1))
        inside = np.hypot(self.xs[cols][None, :] - x, self.ys[rows][:, None] - y) <= r
        return rows, cols, inside

    def reveal(self, x: float, y: float, time: float) -> int:
        """Look from ``(x, y)`` [m] at ``time`` [s]; the number of cells measured.

        Cells of the disc never seen are measured; cells seen before are measured again only
        where the world's height there changed since their last measurement.
        """
        rows, cols, inside = self.disc(x, y)
        if not inside.any():
            return 0
        truth = self.world.heights[rows, cols]
        seen = ~np.isnan(self.seen_time[rows, cols])
        last = self._measured_truth[rows, cols]
        changed = seen & ~((last == truth) | (np.isnan(last) & np.isnan(truth)))
        new = inside & ~seen
        again = inside & changed
        todo = new | again
        count = int(todo.sum())
        if not count:
            return 0
        noise = (self._rng.normal(0.0, self.sensor_noise, count) if self.sensor_noise > 0
                 else np.zeros(count))
        measured = truth[todo] + noise
        block_current = self.current[rows, cols]
        block_current[todo] = measured
        self.current[rows, cols] = block_current
        block_truth = self._measured_truth[rows, cols]
        block_truth[todo] = truth[todo]
        self._measured_truth[rows, cols] = block_truth
        block_first = self.first[rows, cols]
        block_first[new] = block_current[new]
        self.first[rows, cols] = block_first
        block_time = self.seen_time[rows, cols]
        block_time[new] = time
        self.seen_time[rows, cols] = block_time
        if again.any():
            r_idx, c_idx = np.nonzero(again)
            flat = np.ravel_multi_index((r_idx + rows.start, c_idx + cols.start),
                                        self.current.shape)
            self._log.time.extend([float(time)] * flat.size)
            self._log.cell.extend(int(i) for i in flat)
            self._log.height.extend(float(h) for h in block_current[again])
        self._version += 1
        return count

    def heights_at(self, time: float | None = None) -> np.ndarray:
        """(ny, nx) the map as seen at ``time`` [s] (default: now), NaN where unknown."""
        if time is None:
            return np.array(self.current)
        out = np.where(self.seen_time <= time, self.first, np.nan)
        log = self._log
        for t, cell, height in zip(log.time, log.cell, log.height, strict=True):
            if t <= time:
                out.flat[cell] = height
        return out

    def elevation_map(self, time: float | None = None) -> ElevationMap:
        """The map as seen (now, or at ``time`` [s]) as an :class:`~mm_fac.ElevationMap`.

        Unseen cells (and cells seen without ground) are NaN, unknown ground; with
        ``sensor_noise > 0`` a variance layer ``sensor_noise ** 2`` on the known cells.
        Raises :class:`InputError` before anything has been seen.
        """
        if time is None and self._map is not None and self._map_version == self._version:
            return self._map
        heights = self.heights_at(time)
        if np.isnan(heights).all():
            raise InputError("nothing has been seen yet: reveal a pose first")
        variance = (np.where(np.isnan(heights), np.nan, self.sensor_noise ** 2)
                    if self.sensor_noise > 0 else None)
        seen_map = ElevationMap(heights, self.spacing, (float(self.xs[0]), float(self.ys[0])),
                                variance=variance)
        if time is None:
            self._map, self._map_version = seen_map, self._version
        return seen_map

    # -- the file ---------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> pathlib.Path:
        """Write ``seen_map.npz`` atomically (the grid, first heights, times, log, sensor).

        Arrays: ``heights`` (first measurements [m]), ``seen_time`` [s], ``origin``,
        ``spacing``, ``update_time``/``update_cell``/``update_height`` (re-measurements),
        ``sensor_radius``, ``sensor_noise``.
        """
        target = pathlib.Path(path)
        with atomic_open(target, "wb") as stream:
            np.savez_compressed(
                stream, heights=self.first, seen_time=self.seen_time,
                origin=np.array([self.xs[0], self.ys[0]]), spacing=np.array(self.spacing),
                update_time=np.array(self._log.time, dtype=float),
                update_cell=np.array(self._log.cell, dtype=np.int64),
                update_height=np.array(self._log.height, dtype=float),
                sensor_radius=np.array(self.sensor_radius),
                sensor_noise=np.array(self.sensor_noise))
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SeenMap:
        """Read a file written by :meth:`save` (its world holds the seen heights only)."""
        source = pathlib.Path(path)
        try:
            with np.load(source, allow_pickle=False) as data:
                arrays = {k: np.array(data[k]) for k in data.files}
        except (OSError, ValueError, KeyError) as error:
            raise TrajectoryFileError(f"{source} is not a seen map: {error}") from None
        first = arrays["heights"]
        ny, nx = first.shape
        spacing = float(arrays["spacing"])
        x0, y0 = (float(v) for v in arrays["origin"])
        box = (x0, x0 + (nx - 1) * spacing, y0, y0 + (ny - 1) * spacing)
        filled = np.where(np.isnan(first), 0.0, first)
        world = World(ElevationMap(filled, spacing, (x0, y0)), box, spacing)
        seen = cls(world, float(arrays["sensor_radius"]), float(arrays["sensor_noise"]))
        seen.first = first
        seen.seen_time = arrays["seen_time"]
        seen._log = _Log([float(t) for t in arrays["update_time"]],
                         [int(c) for c in arrays["update_cell"]],
                         [float(h) for h in arrays["update_height"]])
        seen.current = seen.heights_at(np.inf)
        seen._version += 1
        return seen
