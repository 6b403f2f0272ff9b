"""Expanding a state: its stable candidate controls and the children they lead to.

Shared by every planner of :mod:`planners`. From a state: draw candidate controls from the
metric's feasible set intersected with the limits after one step (:func:`candidate_rows`) on
the fine grid (never a coarse sub-grid: thin feasible sets, see mm_fac.conventions), integrate
the evolution model (eq. 16 with the unicycle of mm_fac.conventions, plus the arm) for ``dt``
with each, build the children's stability maps in one batch and measure them
(:class:`Evaluator`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac import evolution, fac
from mm_fac.constraints import Constraints
from mm_fac.errors import OutOfMapError, PostureError
from mm_fac.fac import AccelerationGrid
from mm_fac.measures import default_grid, flat_ground_fac, flat_ground_tipover
from mm_fac.robot import Robot
from mm_fac.stability import StabilityMap, stability_map, stability_maps
from mm_fac.state import State
from mm_fac.terrain import Terrain
from planners.config import PlannerConfig, limit_rows
from planners.metrics import Child, Metric, get_metric, lookahead_point, surface_distance


def candidate_rows(robot: Robot, metric: Metric, current: Child, config: PlannerConfig
                   ) -> Constraints:
    """The metric's feasible set at ``current`` intersected with the limits after one step."""
    return metric.candidate_set(current.smap) & limit_rows(robot, current.state, config)


@dataclass(frozen=True)
class Expansion:
    """The children of one state.

    Attributes
    ----------
    controls : np.ndarray
        (k, n_u) candidate controls drawn (0 rows: the state has no stable control within
        the limits).
    children : list of (np.ndarray, Child)
        The controls whose child stays on the map, with the child.
    left_map : int
        Candidates whose step leaves the map.
    no_posture : int
        Candidates whose step ends where the chassis has no exact posture (ground too rough
        or steep for it): dead ends, like a child with FAC 0.
    """

    controls: np.ndarray
    children: list[tuple[np.ndarray, Child]]
    left_map: int = 0
    no_posture: int = 0


class Evaluator:
    """Builds and measures the children of one planning problem.

    ``always_count``: count every child's FAC even when the metric does not need it (the
    search prunes states with FAC 0 whatever its metric).
    """

    def __init__(self, robot: Robot, terrain: Terrain, goal: tuple[float, float],
                 config: PlannerConfig, always_count: bool = False):
        self.robot, self.terrain, self.goal, self.config = robot, terrain, goal, config
        self.metric = get_metric(config.metric)
        self.grid: AccelerationGrid = default_grid(robot, points=config.grid_points)
        self.contact = config.contact
        self.counts = always_count or self.metric.needs_fac
        self.flat_fac = flat_ground_fac(robot, self.grid, self.contact)
        self.flat_tip = flat_ground_tipover(robot, self.grid, self.contact)

    def count(self, smap: StabilityMap) -> int:
        """FAC of a map on the planner's grid (remembered by the map)."""
        return smap.fac(self.grid)

    def child(self, state: State, smap: StabilityMap | None = None) -> Child:
        """``state`` measured: distance to the goal, FAC and tip-over as the metric needs."""
        if smap is None:
            smap = stability_map(self.robot, self.terrain, state, self.contact)
        count, normalized = None, None
        if self.counts:
            count = self.count(smap)
            normalized = count / self.flat_fac if self.flat_fac else 0.0
        tip = None
        if self.metric.needs_tipover:
            margin = smap.tipover_margin(np.zeros(smap.n_controls))
            tip = margin / self.flat_tip if self.flat_tip else 0.0
        origin = lookahead_point(state, self.config.lookahead, self.terrain.bounds)
        return Child(state, smap, surface_distance(self.terrain, origin, self.goal),
                     count, normalized, tip)

    def children(self, states: list[State]) -> list[Child | str]:
        """:meth:`child` of many states with one batch of maps.

        A state off the map is ``"off the map"`` in the list, one without a posture
        ``"no posture"``.
        """
        try:
            maps = stability_maps(self.robot, self.terrain, states, self.contact)
            return [self.child(s, m) for s, m in zip(states, maps, strict=True)]
        except (OutOfMapError, PostureError):
            out: list[Child | str] = []
            for s in states:
                try:
                    out.append(self.child(s))
                except (OutOfMapError, PostureError) as error:
                    out.append(_failure(error))
            return out

    def candidates(self, current: Child, seed: int, n: int | None = None) -> np.ndarray:
        """Up to ``n`` (default ``config.candidates``) controls of :func:`candidate_rows`."""
        rows = candidate_rows(self.robot, self.metric, current, self.config)
        return fac.sample_feasible(rows.G, rows.h, self.grid, n or self.config.candidates,
                                   seed=seed)

    def expand(self, current: Child, seed: int) -> Expansion:
        """The children of ``current`` under its candidate controls (seeded draw).

        The velocity and joint limits hold after the step by construction (linear rows of
        the candidate set, exact for one step).
        """
        controls = self.candidates(current, seed)
        if controls.shape[0] == 0:
            return Expansion(controls, [])
        states = integrate_each(self.terrain, self.robot, current.state, controls,
                                self.config.dt)
        failures = [s for s in states if isinstance(s, str)]
        stepped = [(u, s) for u, s in zip(controls, states, strict=True)
                   if isinstance(s, State)]
        measured = self.children([s for _, s in stepped])
        failures += [c for c in measured if isinstance(c, str)]
        pairs = [(u, c) for (u, _), c in zip(stepped, measured, strict=True)
                 if isinstance(c, Child)]
        return Expansion(controls, pairs, failures.count(OFF_MAP), failures.count(NO_POSTURE))

    def final_control(self, current: Child) -> np.ndarray:
        """The last state's row: its smallest (grid-scaled) stable control.

        Within the velocity limits if possible, else any stable one; zero if it has none.
        """
        config, grid = self.config, self.grid
        for rows in (candidate_rows(self.robot, self.metric, current, config),
                     self.metric.candidate_set(current.smap)):
            options = fac.sample_feasible(rows.G, rows.h, grid, 4 * config.candidates,
                                          seed=config.seed)
            if options.shape[0]:
                scale = np.asarray(grid.upper) - np.asarray(grid.lower)
                return options[int(np.argmin(np.linalg.norm(options / scale, axis=1)))]
        return np.zeros(current.smap.n_controls)


def at_goal(state: State, goal: tuple[float, float], radius: float) -> bool:
    """Whether ``state`` is within ``radius`` [m] of ``goal`` horizontally."""
    return bool(np.hypot(state.x - goal[0], state.y - goal[1]) <= radius)


OFF_MAP, NO_POSTURE = "off the map", "no posture"
"""Why a candidate has no child."""


def _failure(error: Exception) -> str:
    return OFF_MAP if isinstance(error, OutOfMapError) else NO_POSTURE


def integrate_each(terrain: Terrain, robot: Robot, state: State, controls: np.ndarray,
                   dt: float) -> list[State | str]:
    """:func:`mm_fac.evolution.integrate` of every control.

    One batch; only when some candidate leaves the map (``"off the map"`` in its place) or
    meets ground without a posture (``"no posture"``) are they integrated one by one.
    """
    try:
        return list(evolution.integrate(terrain, robot.wheel_offsets, state, controls, dt))
    except (OutOfMapError, PostureError):
        pass
    out: list[State | str] = []
    for u in controls:
        try:
            out.append(evolution.integrate(terrain, robot.wheel_offsets, state, u[None], dt)[0])
        except (OutOfMapError, PostureError) as error:
            out.append(_failure(error))
    return out
