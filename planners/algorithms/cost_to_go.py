"""A coarse cost-to-go around unstable ground: the search's guide (hybrid A*'s 2nd heuristic).

The straight-line time to the goal knows nothing of a ridge in the way: a best-first search
guided by it fills the whole basin in front of the ridge before it tries the way round. This
map tells it the way round. Over a grid of ``cell`` [m] cells, a step from a cell to one of
its 8 neighbours is open when the robot at rest in the cell, facing the neighbour, is stable
(FAC > 0), or, when the planner reverses (``v_min < 0``), facing away from it (backing
towards it; tested only where facing it is not stable); the cost-to-go of a cell is its path
length over open steps to the goal's cells [m] (steps out of a cell with a closed step count
:data:`WALL_SLOWDOWN` times), divided by the top speed ``max(v_max, -v_min)`` [s]. The grid
covers the map less the robot's reach, or on an unbounded terrain the box around start and
goal with a margin of half their distance (at least :data:`MARGIN`).

It is computed lazily, by a reverse resumable A* (Silver, "Cooperative pathfinding", 2005):
an A* from the goal towards the start, resumed whenever a cell it has not closed yet is asked
for (a closed cell's distance is exact, the heuristic being consistent). Only the cells it
opens are tested for passability, in batches of stability maps: the corridor between start and
goal, and its way round what blocks it.

It only orders the search, it never prunes: a cell unstable at rest may still be crossed in
motion, and the search's bound stays the admissible straight-line one
(:func:`planners.algorithms.search.time_to_go`). The arm of a free-arm robot is held at the start's
angles for this map (2-D counts only).
"""

from __future__ import annotations

import dataclasses
import heapq
import math

import numpy as np

from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Terrain
from planners.algorithms.config import PlannerConfig, default_v_min
from planners.algorithms.expansion import stable_states

MARGIN = 3.0
"""Least margin [m] of the guide's box around start and goal on an unbounded terrain."""

WALL_SLOWDOWN = 3.0
"""Length factor of a step out of a cell next to an impassable one (or the map's edge): the
robot, longer than a cell, seldom turns freely there, so the guide keeps a cell away from
walls where it can."""

Cell = tuple[int, int]

_MOVES = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]



def flood_model(contact: ContactModel) -> ContactModel:
    """The model the flood judges ground by: the planner's, but ``cwc`` for ``compliant``.

    Where no distribution within the pyramids can hold the robot (``cwc``), the compliant
    model's cannot either (its set lies inside the cone's), so the flood never walls off
    ground the search could cross; the cone's map costs a tenth of the compliant one's
    (qhull in 6 dimensions, not 6 + n), and the flood tests thousands of steps.
    """
    return dataclasses.replace(contact, name="cwc") if contact.name == "compliant" else contact

class CostToGo:
    """Time [s] to the goal around cells where the robot cannot stand (see the module).

    Parameters
    ----------
    robot, terrain, start, goal, config
        The planning problem; ``config.guide_cell`` is the cell size [m].

    Attributes
    ----------
    tested : int
        Steps tested so far (one stability map each; a reversing planner's step closed facing
        the neighbour is tested again facing away).
    """

    def __init__(self, robot: Robot, terrain: Terrain, start: State,
                 goal: tuple[float, float], config: PlannerConfig):
        self.cell = config.guide_cell
        self.v_max = config.top_speed  # the fastest way, forward or in reverse
        self.reverses = default_v_min(robot, config) < 0
        self.terrain, self.contact = terrain, flood_model(config.contact)
        self.robot = robot.locked(start.arm_angles) if robot.n_arm else robot
        self.grid = default_grid(self.robot, points=config.grid_points)
        reach = float(np.max(np.linalg.norm(robot.wheels.rest_contacts[:, :2], axis=1)))
        if terrain.bounds is not None:
            xmin, xmax, ymin, ymax = terrain.bounds
            self.extent = (xmin + reach, xmax - reach, ymin + reach, ymax - reach)
        else:
            margin = max(MARGIN, 0.5 * math.hypot(goal[0] - start.x, goal[1] - start.y))
            self.extent = (min(start.x, goal[0]) - margin, max(start.x, goal[0]) + margin,
                           min(start.y, goal[1]) - margin, max(start.y, goal[1]) + margin)
        self.target = self._index(start.x, start.y)
        self.goal = (float(goal[0]), float(goal[1]))
        self.open_steps: dict[tuple[Cell, Cell], bool] = {}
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

    def descent(self, x: float, y: float) -> float:
        """Direction [rad] from ``(x, y)`` to the neighbouring cell nearest the goal.

        The way the map leads, for the time a unicycle needs to turn that way; nan where no
        neighbouring cell leads to the goal.
        """
        i, j = self._index(x, y)
        best, target = math.inf, None
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                metres = self._settle((i + di, j + dj))
                if metres < best:
                    best, target = metres, (i + di, j + dj)
        if target is None:
            return math.nan
        if target == (i, j) and best == self.distance.get(target) and best <= self.cell:
            return math.atan2(self.goal[1] - y, self.goal[0] - x)  # at the goal's cells
        cx, cy = self._centre(target)
        return math.atan2(cy - y, cx - x)

    def _index(self, x: float, y: float) -> Cell:
        return int(round(x / self.cell)), int(round(y / self.cell))

    def _centre(self, cell: Cell) -> np.ndarray:
        return np.array([cell[0] * self.cell, cell[1] * self.cell])

    def _inside(self, cell: Cell) -> bool:
        x, y = self._centre(cell)
        xmin, xmax, ymin, ymax = self.extent
        return bool(xmin <= x <= xmax and ymin <= y <= ymax)

    def _to_target(self, cell: Cell) -> float:
        return self.cell * math.hypot(cell[0] - self.target[0], cell[1] - self.target[1])

    def _settle(self, cell: Cell) -> float:
        """Exact distance [m] of ``cell`` to the goal, from the reverse A* resumed till it closes.

        ``inf`` if no open path leads from it to the goal.
        """
        if cell in self.closed:
            return self.distance[cell]
        if not self._inside(cell):
            return math.inf
        while self.frontier:
            _, metres, current = heapq.heappop(self.frontier)
            if current in self.closed or metres > self.distance[current]:
                continue
            self.closed.add(current)
            around = [((current[0] + di, current[1] + dj), step) for di, dj, step in _MOVES]
            sources = [(c, step) for c, step in around if c not in self.closed and self._inside(c)]
            opened = self._open([(c, current) for c, _ in sources])
            edge = not all(self._inside(c) for c, _ in around)
            factor = WALL_SLOWDOWN if edge or not all(opened) else 1.0
            for (source, step), is_open in zip(sources, opened, strict=True):
                reached = metres + step * self.cell * factor
                if is_open and reached < self.distance.get(source, math.inf):
                    self.distance[source] = reached
                    heapq.heappush(self.frontier,
                                   (reached + self._to_target(source), reached, source))
            if current == cell:
                return metres
        self.closed.add(cell)
        self.distance.setdefault(cell, math.inf)
        return self.distance[cell]

    def _open(self, steps: list[tuple[Cell, Cell]]) -> list[bool]:
        """Whether each step is open: the robot at rest in its first cell, facing the second.

        When the planner reverses, also open if it is stable facing away from the second
        (tested only for the steps closed facing it). Memoised.
        """
        unknown = [s for s in dict.fromkeys(steps) if s not in self.open_steps]
        if unknown:
            stable = self._stable_facing(unknown, 0.0)
            if self.reverses:
                closed = [s for s, ok in zip(unknown, stable, strict=True) if not ok]
                backing = dict(zip(closed, self._stable_facing(closed, math.pi), strict=True))
                stable = [ok or backing[s] for s, ok in zip(unknown, stable, strict=True)]
            for step, is_stable in zip(unknown, stable, strict=True):
                self.open_steps[step] = is_stable
        return [self.open_steps[s] for s in steps]

    def _stable_facing(self, steps: list[tuple[Cell, Cell]], turn: float) -> list[bool]:
        """FAC > 0 at rest in each step's first cell, heading towards the second plus ``turn``."""
        if not steps:
            return []
        states = [State(*self._centre(a), math.atan2(b[1] - a[1], b[0] - a[0]) + turn)
                  for a, b in steps]
        self.tested += len(steps)
        return stable_states(self.robot, self.terrain, states, self.contact, self.grid)
