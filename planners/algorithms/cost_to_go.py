"""A coarse cost-to-go around unstable ground: the search's guide (hybrid A*'s 2nd heuristic).

The straight-line time to the goal knows nothing of a ridge in the way: a best-first search
guided by it fills the whole basin in front of the ridge before it tries the way round. This
map tells it the way round. Over a grid of ``cell`` [m] cells (``guide_cell``), a step from a
cell to one of its 8 neighbours is open when the robot at rest in the cell, facing the
neighbour, is stable (FAC > 0), or, when the planner reverses (``v_min < 0``), facing away
from it (backing towards it; tested only where facing it is not stable). By default
(``guide_test = "slopes"``) that is judged without a map: the plane through the ground under
the wheels against the steepest plane the robot stands on at rest in that direction
(:mod:`planners.algorithms.rest_slopes`, a table built once per robot and model), and by the
state's stability map only where the ground under the wheels is not a plane (a contact's
normal more than :data:`~planners.algorithms.rest_slopes.NORMAL_TOLERANCE` off the plane's:
a crest, a ditch, a step); ``guide_test = "maps"`` builds the map of every step. A cell's
distance ``d`` [m] is its path length over open steps to the goal's cells (steps out of a cell
with a closed step, or next to the map's edge, count :data:`WALL_SLOWDOWN` times); its
cost-to-go is ``d / v`` [s], ``v = max(v_max, -v_min)`` the top speed.

**The window: bounded whatever the distance.** The guide covers at most the square of
half-width ``R = guide_radius`` [m] (default 20 m) around the start: the ground a search can
cover within its budget, not the ground between start and goal.

- A goal within the window (``|goal - start|_inf <= R``): the grid covers the map less the
  robot's reach, or on an unbounded terrain the box around start and goal with a margin of
  half their distance (at least :data:`MARGIN`), and ``d`` is exact over it, as it always was.
- A goal beyond it: the grid is the window (within the map, less the reach), and the goal is
  seeded from the window's boundary: each boundary cell ``b`` is a source at the straight-line
  distance ``|b - goal|`` [m], so ``d(c) = min_b (path within the window from c to b +
  |b - goal|)``: exact within the window, the straight line beyond it (the terminal cost of a
  receding-horizon planner). A point outside the window gets the straight line
  ``|p - goal|``.

Its cells and set-up are bounded by ``(2 R / cell)^2`` and ``8 R / cell`` sources, whether
the goal is 10 m or 1e9 m away. On a 5 deg plane the start's value costs about ``7 R / cell``
tested steps (285 at the defaults, 1-1.5 s), a 10 s search asking round it 1,100-1,600 before
its share runs out, for a goal 100 m, 1 km or 1e9 m away alike, where the unbounded map tested
about 25 per cell of the whole corridor (10,350 for a goal 100 m away; 1 km never returned
within 150 s): ``python -m planners.tools.budget_survey``. Asked for a point, the map settles
the cell under it and only those neighbours whose straight line through them (a lower bound)
could beat it: the cells behind the point, whose settling would sweep a wide band of the
corridor, seldom.

It is computed lazily, by a reverse resumable A* (Silver, "Cooperative pathfinding", 2005):
an A* from the goal's (or the boundary's) cells towards the start, resumed whenever a cell it
has not closed yet is asked for (a closed cell's distance is exact, the heuristic being
consistent). Only the cells it opens are tested for passability, in batches of stability
maps: the corridor between start and goal, and its way round what blocks it.

**Deadline-aware.** The A* stops settling once the plan's deadline (``time.perf_counter()``
[s], given by the search: ``time_limit`` from the plan's entry) has passed, or once it has
spent :data:`GUIDE_SHARE` of ``time_limit`` settling; from then on an unsettled cell gets the
straight-line ``|c - goal|`` [m] (``stopped_by`` says why), the cells it closed keep their
exact ``d``. So one heuristic call cannot run away; a map that never stops (every test within
the budget) is deterministic, one that stops depends on the machine's speed.

It only orders the search, it never prunes: a cell unstable at rest may still be crossed in
motion, the straight line beyond the window or after the deadline is a guess, and the
search's bound stays the admissible straight-line one
(:func:`planners.algorithms.search.time_to_go`). The arm of a free-arm robot is held at the
start's angles, rounded to :data:`GUIDE_ARM_STEP`, for this map's stability maps (2-D counts
only), and at zero angles for its slope table (one table per robot, whatever the arm does in a
mission).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time

import numpy as np

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Terrain
from planners.algorithms.config import PlannerConfig, default_v_min
from planners.algorithms.expansion import stable_states
from planners.algorithms.rest_slopes import rest_slopes

MARGIN = 3.0
"""Least margin [m] of the guide's box around start and goal on an unbounded terrain."""

WALL_SLOWDOWN = 3.0
"""Length factor of a step out of a cell next to an impassable one (or the map's edge): the
robot, longer than a cell, seldom turns freely there, so the guide keeps a cell away from
walls where it can."""

GUIDE_ARM_STEP = 0.25
"""Step [rad] the start's arm angles are rounded to for the guide's locked arm (its stability
maps on rough ground)."""

GUIDE_SHARE = 0.5
"""Share of ``time_limit`` the guide may spend settling cells; past it (or past the plan's
deadline) unsettled cells get the straight-line distance."""

TIE = 1e-12
"""Relative tolerance [-] of a tie between two cells' distances: rounding, not a difference
(1 mm at 1e9 m, where a cell's sideways offset changes the straight line by 1e-10 m)."""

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

def _held(robot: Robot, angles: np.ndarray, fallback: np.ndarray) -> Robot:
    """``robot`` with its arm locked at ``angles`` [rad], else at ``fallback`` [rad].

    ``fallback`` where ``angles`` lie outside a joint's limits (a rounded angle past a limit;
    zero outside a Panda's); the robot itself without a free arm.
    """
    if not robot.n_arm:
        return robot
    try:
        return robot.locked(angles)
    except InputError:
        return robot.locked(fallback)


class CostToGo:
    """Time [s] to the goal around cells where the robot cannot stand (see the module).

    Parameters
    ----------
    robot, terrain, start, goal, config
        The planning problem; ``config.guide_cell`` is the cell size [m], ``config.guide_radius``
        the window's half-width [m], ``config.time_limit`` [s] bounds its settling
        (:data:`GUIDE_SHARE`).
    deadline : float or None
        ``time.perf_counter()`` [s] past which no cell is settled (``None``: none but the
        share).

    Attributes
    ----------
    tested : int
        Steps tested so far (one stability map each; a reversing planner's step closed facing
        the neighbour is tested again facing away).
    windowed : bool
        Whether the goal lies beyond the window (seeded from its boundary).
    stopped_by : str or None
        ``"deadline"`` or ``"share"`` once settling has stopped, else ``None``.
    seconds : float
        Time [s] spent settling cells so far.
    """

    def __init__(self, robot: Robot, terrain: Terrain, start: State,
                 goal: tuple[float, float], config: PlannerConfig,
                 deadline: float | None = None):
        self.cell = config.guide_cell
        self.v_max = config.top_speed  # the fastest way, forward or in reverse
        self.reverses = default_v_min(robot, config) < 0
        self.terrain, self.contact = terrain, flood_model(config.contact)
        angles = np.asarray(start.arm_angles, dtype=float)
        rounded = np.round(angles / GUIDE_ARM_STEP) * GUIDE_ARM_STEP
        self.robot = _held(robot, rounded, angles)
        self.grid = default_grid(self.robot, points=config.grid_points)
        self.slopes = None
        if config.guide_test == "slopes":  # one table per robot: its arm at zero angles
            resting = _held(robot, np.zeros_like(angles), angles)
            self.slopes = rest_slopes(resting, self.contact, config.grid_points)
        self.mapped = 0  # steps judged by a stability map (every one with guide_test "maps")
        self.deadline, self.budget = deadline, GUIDE_SHARE * config.time_limit
        self.seconds, self.stopped_by = 0.0, None
        reach = float(np.max(np.linalg.norm(robot.wheels.rest_contacts[:, :2], axis=1)))
        self.map_extent = None if terrain.bounds is None else (
            terrain.bounds[0] + reach, terrain.bounds[1] - reach,
            terrain.bounds[2] + reach, terrain.bounds[3] - reach)
        self.target = self._index(start.x, start.y)
        self.goal = (float(goal[0]), float(goal[1]))
        span = max(1, int(math.ceil(config.guide_radius / self.cell)))
        gi, gj = self._index(*goal)
        self.windowed = max(abs(gi - self.target[0]), abs(gj - self.target[1])) > span
        self.window = (self.target[0] - span, self.target[0] + span,
                       self.target[1] - span, self.target[1] + span)
        if self.windowed or self.map_extent is not None:
            self.extent = self.map_extent  # the window bounds the cells (_inside)
        else:
            margin = max(MARGIN, 0.5 * math.hypot(goal[0] - start.x, goal[1] - start.y))
            self.extent = (min(start.x, goal[0]) - margin, max(start.x, goal[0]) + margin,
                           min(start.y, goal[1]) - margin, max(start.y, goal[1]) + margin)
        self.open_steps: dict[tuple[Cell, Cell], bool] = {}
        self.distance: dict[Cell, float] = {}
        self.closed: set[Cell] = set()
        self.frontier: list[tuple[float, float, Cell]] = []
        self.tested = 0
        if self.windowed:
            i0, i1, j0, j1 = self.window
            sources = [(i, j) for i in range(i0, i1 + 1) for j in (j0, j1)]
            sources += [(i, j) for i in (i0, i1) for j in range(j0 + 1, j1)]
        else:
            radius = max(config.goal_radius, self.cell)
            reach_cells = int(math.ceil(radius / self.cell))
            sources = [(i, j) for i in range(gi - reach_cells, gi + reach_cells + 1)
                       for j in range(gj - reach_cells, gj + reach_cells + 1)
                       if math.hypot(*self._centre((i, j)) - np.asarray(goal)) <= radius]
            sources = sources or [(gi, gj)]
        for cell in sources:
            if self._inside(cell):
                d = self._straight(cell)
                self.distance[cell] = d
                heapq.heappush(self.frontier, (d + self._to_target(cell), d, cell))

    def __call__(self, x: float, y: float) -> float:
        """Cost-to-go [s] at ``(x, y)``.

        The least over the nearest cell and its 8 neighbours of the cell's time plus the
        straight-line time to its centre (continuous in ``(x, y)``, so that progress within a
        cell shows); ``inf`` where no passable cell nearby leads to the goal. Beyond the
        window (a goal beyond it), the straight-line time to the goal.
        """
        i, j = self._index(x, y)
        if self.windowed and not self._in_window((i, j)):
            return math.hypot(x - self.goal[0], y - self.goal[1]) / self.v_max
        best = self._through((i, j), x, y)  # the nearest cell first: a bound for the others
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                cell = (i + di, j + dj)
                if (di or dj) and not self._may_beat(cell, x, y, best):
                    continue
                best = min(best, self._through(cell, x, y))
        return best / self.v_max

    def _through(self, cell: Cell, x: float, y: float) -> float:
        """Distance [m] from ``(x, y)`` to the goal through ``cell``'s centre (``inf``: none)."""
        metres = self._settle(cell)
        if not math.isfinite(metres):
            return math.inf
        cx, cy = self._centre(cell)
        return metres + math.hypot(x - cx, y - cy)

    def _may_beat(self, cell: Cell, x: float, y: float, best: float) -> bool:
        """Whether ``cell`` may lead from ``(x, y)`` to the goal in less than ``best`` [m].

        A closed cell is looked up; an open one is settled only if its lower bound, the
        straight line from ``(x, y)`` through its centre to the goal (every step is at least
        as long as the line, a source starts at its straight line), is below ``best``: the
        cells behind the asked one are seldom settled (their values unchanged: the reverse A*
        closes cells in one order however it is asked).
        """
        if cell in self.closed or not math.isfinite(best):
            return True
        cx, cy = self._centre(cell)
        bound = self._straight(cell) + math.hypot(x - cx, y - cy)
        return bound <= best + TIE * (1.0 + best)  # rounding: never skip a tie

    def descent(self, x: float, y: float) -> float:
        """Direction [rad] from ``(x, y)`` to the neighbouring cell nearest the goal.

        The way the map leads, for the time a unicycle needs to turn that way; nan where no
        neighbouring cell leads to the goal.
        """
        i, j = self._index(x, y)
        bound = self._settle((i, j))  # first: a bound the others must beat
        heading = math.atan2(self.goal[1] - y, self.goal[0] - x)
        along = (math.cos(heading), math.sin(heading))

        def order(offset: Cell) -> tuple[float, float]:
            # nearest the goal first; among equals (1e9 m away: rounding) the step most along
            # the way to the goal; then the old order (a stable sort)
            di, dj = offset
            aligned = (di * along[0] + dj * along[1]) / math.hypot(di, dj) if di or dj else 0.0
            return self._straight((i + di, j + dj)), -aligned

        best, target = math.inf, None
        for di, dj in sorted(((di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)), key=order):
            cell, straight = (i + di, j + dj), self._straight((i + di, j + dj))
            limit = min(bound, best)
            if math.isfinite(limit) and straight > limit + TIE * (1.0 + limit):
                break  # its straight line, a lower bound, is beaten already (and the rest's)
            if target is not None and best <= bound and straight >= best - TIE * (1.0 + best):
                break  # it (and the rest) can at most tie, and a tie keeps the earlier one
            metres = self._settle(cell)
            if math.isfinite(metres) and (target is None
                                          or metres < best - TIE * (1.0 + abs(best))):
                best, target = metres, cell  # a tie (rounding) keeps the one nearer the goal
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

    def _straight(self, cell: Cell) -> float:
        """Straight-line distance [m] from the cell's centre to the goal."""
        return math.hypot(cell[0] * self.cell - self.goal[0], cell[1] * self.cell - self.goal[1])

    def _in_window(self, cell: Cell) -> bool:
        i0, i1, j0, j1 = self.window
        return i0 <= cell[0] <= i1 and j0 <= cell[1] <= j1

    def _on_map(self, cell: Cell) -> bool:
        if self.extent is None:
            return True
        x, y = self._centre(cell)
        xmin, xmax, ymin, ymax = self.extent
        return bool(xmin <= x <= xmax and ymin <= y <= ymax)

    def _inside(self, cell: Cell) -> bool:
        return (not self.windowed or self._in_window(cell)) and self._on_map(cell)

    def _to_target(self, cell: Cell) -> float:
        return self.cell * math.hypot(cell[0] - self.target[0], cell[1] - self.target[1])

    def _out_of_time(self, since: float) -> bool:
        """Whether settling must stop (sets :attr:`stopped_by`); ``since``: this call's start."""
        now = time.perf_counter()
        if self.deadline is not None and now >= self.deadline:
            self.stopped_by = "deadline"
        elif self.seconds + (now - since) >= self.budget:
            self.stopped_by = "share"
        return self.stopped_by is not None

    def _settle(self, cell: Cell) -> float:
        """Exact distance [m] of ``cell`` to the goal, from the reverse A* resumed till it closes.

        ``inf`` if no open path leads from it to the goal (or it lies off the map); the
        straight line outside the window, or once settling has stopped (the module).
        """
        if cell in self.closed:
            return self.distance[cell]
        if self.windowed and not self._in_window(cell) and self._on_map(cell):
            return self._straight(cell)
        if not self._inside(cell):
            return math.inf
        if self.stopped_by is not None:
            return self._straight(cell)
        since = time.perf_counter()
        try:
            while self.frontier:
                if self._out_of_time(since):
                    return self._straight(cell)
                _, metres, current = heapq.heappop(self.frontier)
                if current in self.closed or metres > self.distance[current]:
                    continue
                self.closed.add(current)
                around = [((current[0] + di, current[1] + dj), step) for di, dj, step in _MOVES]
                sources = [(c, step) for c, step in around
                           if c not in self.closed and self._inside(c)]
                opened = self._open([(c, current) for c, _ in sources])
                # the map's edge is a wall; the window's is not (its cells are the sources)
                walls = self._on_map if self.windowed else self._inside
                edge = not all(walls(c) for c, _ in around)
                factor = WALL_SLOWDOWN if edge or not all(opened) else 1.0
                for (source, step), is_open in zip(sources, opened, strict=True):
                    reached = metres + step * self.cell * factor
                    if is_open and reached < self.distance.get(source, math.inf):
                        self.distance[source] = reached
                        heapq.heappush(self.frontier,
                                       (reached + self._to_target(source), reached, source))
                if current == cell:
                    return metres
        finally:
            self.seconds += time.perf_counter() - since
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
        self.tested += len(steps)
        centres = np.array([self._centre(a) for a, _ in steps])
        headings = np.array([math.atan2(b[1] - a[1], b[0] - a[0]) + turn for a, b in steps])
        if self.slopes is None:
            self.mapped += len(steps)
            return stable_states(self.robot, self.terrain,
                                 [State(x, y, h) for (x, y), h in zip(centres, headings,
                                                                      strict=True)],
                                 self.contact, self.grid)
        out, planar = self.slopes.judge(self.robot, self.terrain, centres[:, 0], centres[:, 1],
                                        headings)
        rough = np.flatnonzero(~planar)  # not a plane under the wheels: the map decides
        if rough.size:
            self.mapped += rough.size
            out[rough] = stable_states(self.robot, self.terrain,
                                       [State(*centres[k], headings[k]) for k in rough],
                                       self.contact, self.grid)
        return [bool(v) for v in out]
