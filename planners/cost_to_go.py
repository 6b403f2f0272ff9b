"""A coarse cost-to-go around unstable ground: the search's guide (hybrid A*'s 2nd heuristic).

The straight-line time to the goal knows nothing of a ridge in the way: a best-first search
guided by it fills the whole basin in front of the ridge before it tries the way round. This
map tells it the way round. Over a grid of ``cell`` [m] cells, a cell is passable when the
robot at rest there is stable (FAC > 0) for at least one of :data:`HEADINGS`; the cost-to-go
of a cell is its 8-connected path length to the goal's cells through passable cells [m]
(steps out of a cell next to an impassable one count :data:`WALL_SLOWDOWN` times), divided by
``v_max`` [s].

It is computed lazily, by a reverse resumable A* (Silver, "Cooperative pathfinding", 2005):
an A* from the goal towards the start, resumed whenever a cell it has not closed yet is asked
for (a closed cell's distance is exact, the heuristic being consistent). Only the cells it
opens are tested for passability, in batches of stability maps: the corridor between start and
goal, and its way round what blocks it.

It only orders the search, it never prunes: a cell unstable at rest may still be crossed in
motion, and the search's bound stays the admissible straight-line one
(:func:`planners.search.time_to_go`). The arm of a free-arm robot is held at the start's
angles for this map (2-D counts only).
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from mm_fac.errors import OutOfMapError, PostureError
from mm_fac.measures import default_grid
from mm_fac.robot import Robot
from mm_fac.stability import stability_maps, state_fac
from mm_fac.state import State
from mm_fac.terrain import Terrain
from planners.config import PlannerConfig

HEADINGS = (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi)
"""Headings [rad] a cell is tried with."""

WALL_SLOWDOWN = 3.0
"""Length factor of a step out of a cell next to an impassable one (or the map's edge): the
robot, longer than a cell, seldom fits through such a cell in every direction, so the guide
keeps a cell away from walls where it can."""

Cell = tuple[int, int]

_MOVES = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


class CostToGo:
    """Time [s] to the goal around cells where the robot cannot stand (see the module).

    Parameters
    ----------
    robot, terrain, start, goal, config
        The planning problem; ``config.guide_cell`` is the cell size [m].

    Attributes
    ----------
    tested : int
        Cells tested for passability so far (each costs ``len(HEADINGS)`` stability maps).
    """

    def __init__(self, robot: Robot, terrain: Terrain, start: State,
                 goal: tuple[float, float], config: PlannerConfig):
        self.cell = config.guide_cell
        self.v_max = config.v_max
        self.terrain, self.contact = terrain, config.contact
        self.robot = robot.locked(start.arm_angles) if robot.n_arm else robot
        self.grid = default_grid(self.robot, points=config.grid_points)
        reach = float(np.max(np.linalg.norm(robot.wheel_offsets[:, :2], axis=1)))
        self.extent = None if terrain.bounds is None else (
            terrain.bounds[0] + reach, terrain.bounds[1] - reach,
            terrain.bounds[2] + reach, terrain.bounds[3] - reach)
        self.target = self._index(start.x, start.y)
        self.passable: dict[Cell, bool] = {}
        self.distance: dict[Cell, float] = {}
        self.closed: set[Cell] = set()
        self.frontier: list[tuple[float, float, Cell]] = []
        self.tested = 0
        radius = max(config.goal_radius, self.cell)
        gi, gj = self._index(*goal)
        span = int(math.ceil(radius / self.cell))
        sources = [(i, j) for i in range(gi - span, gi + span + 1)
                   for j in range(gj - span, gj + span + 1)
                   if math.hypot(*self._centre((i, j)) - np.asarray(goal)) <= radius]
        for cell in sources or [(gi, gj)]:
            if self._inside(cell):
                d = float(math.hypot(*(self._centre(cell) - np.asarray(goal))))
                self.distance[cell] = d
                heapq.heappush(self.frontier, (d + self._to_target(cell), d, cell))

    def __call__(self, x: float, y: float) -> float:
        """Cost-to-go [s] at ``(x, y)``.

        The least over the nearest cell and its 8 neighbours of the cell's time plus the
        straight-line time to its centre (continuous in ``(x, y)``, so that progress within a
        cell shows); ``inf`` where no passable cell nearby leads to the goal.
        """
        i, j = self._index(x, y)
        best = math.inf
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                cell = (i + di, j + dj)
                metres = self._settle(cell)
                if math.isfinite(metres):
                    cx, cy = self._centre(cell)
                    best = min(best, (metres + math.hypot(x - cx, y - cy)) / self.v_max)
        return best

    def _index(self, x: float, y: float) -> Cell:
        return int(round(x / self.cell)), int(round(y / self.cell))

    def _centre(self, cell: Cell) -> np.ndarray:
        return np.array([cell[0] * self.cell, cell[1] * self.cell])

    def _inside(self, cell: Cell) -> bool:
        if self.extent is None:
            return True
        x, y = self._centre(cell)
        xmin, xmax, ymin, ymax = self.extent
        return bool(xmin <= x <= xmax and ymin <= y <= ymax)

    def _to_target(self, cell: Cell) -> float:
        return self.cell * math.hypot(cell[0] - self.target[0], cell[1] - self.target[1])

    def _settle(self, cell: Cell) -> float:
        """Exact distance [m] of ``cell`` to the goal, from the reverse A* resumed till it closes.

        ``inf`` if it is impassable or no passable path reaches it.
        """
        if cell in self.closed:
            return self.distance[cell]
        if not self._inside(cell) or not self._is_passable([cell])[0]:
            return math.inf
        while self.frontier:
            _, metres, current = heapq.heappop(self.frontier)
            if current in self.closed or metres > self.distance[current]:
                continue
            self.closed.add(current)
            neighbours = [(current[0] + di, current[1] + dj, step) for di, dj, step in _MOVES]
            fresh = [(i, j) for i, j, _ in neighbours
                     if (i, j) not in self.closed and self._inside((i, j))]
            passable = dict(zip(fresh, self._is_passable(fresh), strict=True))
            walled = not all(self.passable.get((i, j), False) for i, j, _ in neighbours)
            factor = WALL_SLOWDOWN if walled else 1.0
            for i, j, step in neighbours:
                if not passable.get((i, j), False):
                    continue
                reached = metres + step * self.cell * factor
                if reached < self.distance.get((i, j), math.inf):
                    self.distance[(i, j)] = reached
                    heapq.heappush(self.frontier,
                                   (reached + self._to_target((i, j)), reached, (i, j)))
            if current == cell:
                return metres
        self.closed.add(cell)
        self.distance.setdefault(cell, math.inf)
        return self.distance[cell]

    def _is_passable(self, cells: list[Cell]) -> list[bool]:
        """Whether the robot at rest in each cell is stable for some heading (memoised)."""
        unknown = [c for c in dict.fromkeys(cells) if c not in self.passable]
        if unknown:
            states = [State(*self._centre(c), heading) for c in unknown for heading in HEADINGS]
            stable = self._stable(states)
            for k, c in enumerate(unknown):
                self.passable[c] = any(stable[k * len(HEADINGS):(k + 1) * len(HEADINGS)])
            self.tested += len(unknown)
        return [self.passable[c] for c in cells]

    def _stable(self, states: list[State]) -> list[bool]:
        try:
            maps = stability_maps(self.robot, self.terrain, states, self.contact)
            return [state_fac(m, self.grid) > 0 for m in maps]
        except (OutOfMapError, PostureError):
            out = []
            for state in states:
                try:
                    smap = stability_maps(self.robot, self.terrain, [state], self.contact)[0]
                except (OutOfMapError, PostureError):
                    out.append(False)
                    continue
                out.append(state_fac(smap, self.grid) > 0)
            return out
