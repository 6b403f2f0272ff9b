"""Expanding a state: its stable candidate controls and the children they lead to.

Shared by every planner of :mod:`planners`. From a state: draw candidate controls from the
metric's feasible set intersected with the limits after one step (:func:`candidate_rows`: the
speeds, the drive's wheel speeds, the arm's joints; ``v_min < 0`` drives in reverse) on
the fine grid (never a coarse sub-grid: thin feasible sets, see mm_fac.conventions), integrate
the evolution model (eq. 16 with the unicycle of mm_fac.conventions, plus the arm) for ``dt``
with each, build the children's stability maps in one batch and measure them
(:class:`Evaluator`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mm_fac import fac
from mm_fac.errors import InputError, OutOfMapError, PostureError
from mm_fac.fac import AccelerationGrid
from mm_fac.fac.constraints import Constraints
from mm_fac.motion import evolution
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot
from mm_fac.stability.map import (
    StabilityMap,
    default_grid,
    flat_ground_fac,
    flat_ground_margin,
    flat_ground_tipover,
    stability_map,
    stability_map_batch,
)
from mm_fac.world.terrain import Terrain
from planners.algorithms.config import PlannerConfig, default_v_min, limit_rows
from planners.algorithms.metrics import Child, Metric, get_metric, lookahead_point, surface_distance
from planners.algorithms.walls import check_goal_ground

PLANNING_HALF_WIDTH = 0.01
"""Half-width (share of the grid) of the FAC estimates the planners use beyond the exact
counter's budget (more than two free arm joints): about 25000 sampled grid points a child."""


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
    via : list of list of Child
        With a control held for several steps (``hold``), the states it passes on the way
        to each child (one list per child, empty for one step).
    unstable_via : int
        Held controls dropped on the way: a state passed with FAC 0, or where the control
        is outside its stable set.
    kept : list of int
        The index in ``controls`` of each child.
    """

    controls: np.ndarray
    children: list[tuple[np.ndarray, Child]]
    left_map: int = 0
    no_posture: int = 0
    via: list[list[Child]] = field(default_factory=list)
    unstable_via: int = 0
    kept: list[int] = field(default_factory=list)


class Evaluator:
    """Builds and measures the children of one planning problem.

    ``always_count``: count every child's FAC even when the metric does not need it (the
    search prunes states with FAC 0 whatever its metric). ``surface``: a child's distance is
    the metric's (:func:`planners.algorithms.metrics.surface_distance` from its look-ahead
    point), else the horizontal distance from the child (the search orders by its own
    heuristics).

    With ``config.terrain_sigma = K > 0`` every state is also mapped on the map's envelope
    grounds ``h +- K sigma`` (:func:`mm_fac.world.uncertainty.sigma_grounds`, built once per
    map): the child's ``fac`` (and ``normalized_fac``) is the least of its counts on the
    map and on both envelopes; its ``smap`` stays the map's (the posture the evolution model
    moves on, and the set the next controls are drawn from). A state off an envelope (on
    ground whose variance is unknown) is off the map. Raises :class:`InputError` for a
    terrain without a variance layer.
    """

    def __init__(self, robot: Robot, terrain: Terrain, goal: tuple[float, float],
                 config: PlannerConfig, always_count: bool = False, surface: bool = True):
        self.robot, self.terrain, self.goal, self.config = robot, terrain, goal, config
        self.metric = get_metric(config.metric)
        self.grid: AccelerationGrid = default_grid(robot, points=config.grid_points)
        self.contact = config.contact
        self.counts = always_count or self.metric.needs_fac
        self.surface = surface
        self._held: dict[int, PlannerConfig] = {1: config}
        self.grounds: tuple[Terrain, ...] = ()
        if config.terrain_sigma > 0:
            from mm_fac.world.uncertainty import sigma_grounds

            self.grounds = sigma_grounds(terrain, config.terrain_sigma)
            self.counts = True
        self.flat_fac = flat_ground_fac(robot, self.grid, self.contact)
        self.flat_tip = flat_ground_tipover(robot, self.grid, self.contact)
        self.flat_margin = (flat_ground_margin(robot, self.metric.margin, self.contact)
                            if self.metric.margin else 0.0)

    def count(self, smap: StabilityMap) -> int:
        """FAC of a map on the planner's grid (remembered by the map).

        Beyond the exact counter's budget, an estimate to :data:`PLANNING_HALF_WIDTH`.
        """
        return smap.fac_or_estimate(self.grid, half_width=PLANNING_HALF_WIDTH)

    def child(self, state: State, smap: StabilityMap | None = None,
              envelopes: list[StabilityMap] | None = None) -> Child:
        """``state`` measured: distance to the goal, FAC and tip-over as the metric needs.

        ``envelopes``: its maps on :attr:`grounds` if already built (else built here).
        """
        if smap is None:
            smap = stability_map(self.robot, self.terrain, state, self.contact)
        count, normalized = None, None
        if self.counts:
            count = self.count(smap)
            if self.grounds:
                if envelopes is None:
                    envelopes = [stability_map(self.robot, g, state, self.contact)
                                 for g in self.grounds]
                count = min(count, *(self.count(m) for m in envelopes))
            normalized = count / self.flat_fac if self.flat_fac else 0.0
        tip = None
        if self.metric.needs_tipover:
            margin = smap.tipover_margin(np.zeros(smap.n_controls))
            tip = margin / self.flat_tip if self.flat_tip else 0.0
        other = None
        if self.metric.margin:
            value = smap.margin(self.metric.margin)
            other = value / self.flat_margin if self.flat_margin else 0.0
        if self.surface:
            origin = lookahead_point(state, self.config.lookahead, self.terrain.bounds)
            distance = surface_distance(self.terrain, origin, self.goal)
        else:
            distance = float(np.hypot(self.goal[0] - state.x, self.goal[1] - state.y))
        return Child(state, smap, distance, count, normalized, tip, other)

    def children(self, states: list[State]) -> list[Child | str]:
        """:meth:`child` of many states with one batch of maps.

        A state off the map is ``"off the map"`` in the list, one without a posture
        ``"no posture"``.
        """
        try:
            maps = stability_map_batch(self.robot, self.terrain, states, self.contact)
            if not self.grounds:
                return [self.child(s, m) for s, m in zip(states, maps, strict=True)]
            envelopes = [stability_map_batch(self.robot, g, states, self.contact)
                         for g in self.grounds]
            return [self.child(s, m, list(e))
                    for s, m, *e in zip(states, maps, *envelopes, strict=True)]
        except (OutOfMapError, PostureError):
            out: list[Child | str] = []
            for s in states:
                try:
                    out.append(self.child(s))
                except (OutOfMapError, PostureError) as error:
                    out.append(_failure(error))
            return out

    def candidates(self, current: Child, seed: int, n: int | None = None,
                   varied: bool = False, config: PlannerConfig | None = None) -> np.ndarray:
        """Up to ``n`` (default ``config.candidates``) controls of :func:`candidate_rows`.

        ``varied`` (the search): a quarter of them are drawn where the speed after the step
        is at most :data:`CREEP_SPEED` (turning on the spot, braking; ``|v|`` when reversing:
        braking a reverse and the gear change count as slow), with a free arm a
        quarter where every joint's rate after the step is at most :data:`CALM_ARM_RATE`
        (the arm keeping still), the rest from the whole set. The whole set alone is drawn
        in the order of the grid's first axis, ``vdot``, and leaves the slow controls few.
        When the settings reverse (``v_min < 0``) the rest is drawn where the state keeps its
        direction of travel (:func:`onward_rows`: braking to a stop included; forward from
        rest), so that a reversing planner spends no more children on turning back than a
        forward one: the gear change is a slow control (the slow quarter holds
        ``|v'| <= CREEP_SPEED`` both ways), and a state already reversing goes on reversing
        at any speed. Where too few ways on are stable (at rest facing up a slope too steep
        to hold: none) the whole set fills the draw.
        ``config``: the settings whose ``dt`` the limits hold after (default the planner's).
        """
        config = config or self.config
        n = n or config.candidates
        rows = candidate_rows(self.robot, self.metric, current, config)
        if not varied:
            return fac.sample_feasible(rows.G, rows.h, self.grid, n, seed=seed)
        reverses = default_v_min(self.robot, config) < 0
        subsets = [rows & creep_rows(self.robot, current.state, config.dt, reverses)]
        if self.robot.n_arm:
            subsets.append(rows & calm_arm_rows(self.robot, current.state, config.dt))
        drawn = [fac.sample_feasible(sub.G, sub.h, self.grid, n // 4, seed=seed)
                 for sub in subsets]
        taken = sum(d.shape[0] for d in drawn)
        rest = rows
        if reverses:  # on its way: the direction of travel, forward from creep speed or rest
            rest = rows & onward_rows(self.robot, current.state, config.dt)
        drawn.append(fac.sample_feasible(rest.G, rest.h, self.grid, n - taken, seed=seed))
        taken += drawn[-1].shape[0]
        if rest is not rows and taken < n:  # too few ways on: turning back fills the draw
            drawn.append(fac.sample_feasible(rows.G, rows.h, self.grid, n - taken, seed=seed))
        both = np.concatenate(drawn)
        return np.unique(both, axis=0) if both.shape[0] else both

    def held(self, hold: int) -> PlannerConfig:
        """The settings whose limits hold after ``hold`` steps of ``dt`` (one control held)."""
        if hold not in self._held:
            self._held[hold] = replace(self.config, dt=hold * self.config.dt)
        return self._held[hold]

    def expand(self, current: Child, seed: int, varied: bool = False, hold: int = 1,
               n: int | None = None) -> Expansion:
        """The children of ``current`` under its candidate controls (seeded draw).

        Each control is held for ``hold`` steps of ``dt``; a child is kept only if every
        state on the way has FAC > 0 and the control in its stable set (the states on the
        way are :attr:`Expansion.via`); ``n`` candidates (default ``config.candidates``).
        The velocity and joint limits hold at the child by
        construction (linear rows of the candidate set for ``hold dt``, exact) and so, speeds
        being linear in time, at every state on the way. ``varied``: see :meth:`candidates`.
        """
        controls = self.candidates(current, seed, n, varied=varied, config=self.held(hold))
        if controls.shape[0] == 0:
            return Expansion(controls, [])
        return self.follow([current] * controls.shape[0], controls, hold)

    def follow(self, parents: list[Child], controls: np.ndarray, hold: int = 1) -> Expansion:
        """The child of each ``parents[i]`` under ``controls[i]`` held ``hold`` steps of ``dt``.

        What :meth:`expand` does with the candidates of one state, for pairs of any parents
        (one batch of posture solves and maps per step): a pair is kept only if every state on
        the way has FAC > 0 and the control in its stable set; the limits are the caller's
        (the candidates' rows). :attr:`Expansion.children` and :attr:`Expansion.via` are in
        the order of the pairs kept; :attr:`Expansion.kept` their indices.
        """
        lanes: list[tuple[int, list[Child]]] = [(k, [p]) for k, p in enumerate(parents)]
        failures: list[str] = []
        unstable = 0
        for step in range(hold):
            if step:  # the held control must stay stable at the state it reached
                kept = [(k, path) for k, path in lanes if path[-1].fac
                        and self.metric.candidate_set(path[-1].smap).feasible(controls[k])]
                unstable += len(lanes) - len(kept)
                lanes = kept
                if not lanes:
                    break
            starts = [path[-1].state for _, path in lanes]
            pitch = np.array([float(path[-1].smap.motion.posture.pitch) for _, path in lanes])
            states = integrate_each(self.terrain, self.robot, starts,
                                    np.array([controls[k] for k, _ in lanes]), self.config.dt,
                                    pitch)
            failures += [s for s in states if isinstance(s, str)]
            stepped = [(lane, s) for lane, s in zip(lanes, states, strict=True)
                       if isinstance(s, State)]
            measured = self.children([s for _, s in stepped])
            failures += [c for c in measured if isinstance(c, str)]
            lanes = [(k, [*path, c]) for ((k, path), _), c in zip(stepped, measured, strict=True)
                     if isinstance(c, Child)]
        return Expansion(controls, [(controls[k], path[-1]) for k, path in lanes],
                         failures.count(OFF_MAP), failures.count(NO_POSTURE),
                         [path[1:-1] for _, path in lanes], unstable, [k for k, _ in lanes])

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


CREEP_SPEED = 0.1
"""Speed bound [m/s] after the step of the slow quarter of a search's candidates
(:meth:`Evaluator.candidates`)."""

CALM_ARM_RATE = 0.5
"""Rate bound [rad/s] of every arm joint after the step of the calm-arm quarter of a search's
candidates (:meth:`Evaluator.candidates`)."""


def creep_rows(robot: Robot, state: State, dt: float, reverses: bool = False) -> Constraints:
    """``v + vdot dt <= CREEP_SPEED`` as ``G u <= h``; ``reverses``: ``|v + vdot dt|``."""
    G = np.zeros((1 + reverses, 2 + robot.n_arm))  # noqa: N806 - the name of the math
    G[0, 0] = dt
    h = [CREEP_SPEED - state.v]
    names = ["speed after the step <= creep"]
    if reverses:
        G[1, 0] = -dt
        h.append(CREEP_SPEED + state.v)
        names.append("reverse speed after the step <= creep")
    return Constraints(G, np.array(h), tuple(names))


def onward_rows(robot: Robot, state: State, dt: float) -> Constraints:
    """``d (v + vdot dt) >= 0`` as ``G u <= h``: on its way after the step.

    ``d = -1`` when reversing (``v < 0``), else ``+1``: from rest a robot's way is forward.
    """
    direction = -1.0 if state.v < 0 else 1.0
    G = np.zeros((1, 2 + robot.n_arm))  # noqa: N806 - the name of the math
    G[0, 0] = -direction * dt
    return Constraints(G, np.array([direction * state.v]), ("direction of travel kept",))


def calm_arm_rows(robot: Robot, state: State, dt: float) -> Constraints:
    """``|phi_dot_j + phi_ddot_j dt| <= CALM_ARM_RATE`` for every arm joint, as ``G u <= h``."""
    n_u = 2 + robot.n_arm
    G = np.zeros((2 * robot.n_arm, n_u))  # noqa: N806 - the name of the math
    h = np.empty(2 * robot.n_arm)
    names = []
    for j in range(robot.n_arm):
        G[2 * j, 2 + j], G[2 * j + 1, 2 + j] = dt, -dt
        h[2 * j] = CALM_ARM_RATE - state.arm_rates[j]
        h[2 * j + 1] = CALM_ARM_RATE + state.arm_rates[j]
        names += [f"{robot.arm_joint_names[j]} calm rate <= max",
                  f"{robot.arm_joint_names[j]} calm rate >= min"]
    return Constraints(G, h, tuple(names))


def stable_states(robot: Robot, terrain: Terrain, states: list[State], contact: ContactModel,
                  grid: AccelerationGrid) -> list[bool]:
    """FAC > 0 for each state (one batch of maps); False off the map or without a posture.

    FAC as :meth:`~mm_fac.stability.map.StabilityMap.fac_or_estimate` counts it: exact within
    the counter's budget, else estimated.
    """
    try:
        maps = stability_map_batch(robot, terrain, states, contact)
        return [m.fac_or_estimate(grid) > 0 for m in maps]
    except (OutOfMapError, PostureError):
        out = []
        for state in states:
            try:
                smap = stability_map(robot, terrain, state, contact)
            except (OutOfMapError, PostureError):
                out.append(False)
                continue
            out.append(smap.fac_or_estimate(grid) > 0)
        return out


def checked_problem(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float]
                    ) -> tuple[float, float]:
    """``goal`` as floats, after the checks every planner makes before it starts.

    Raises :class:`InputError` if ``start`` has another number of arm joints than ``robot``
    or the goal stands on an unknown cell of a map
    (:func:`planners.algorithms.walls.check_goal_ground`), :class:`OutOfMapError` if the
    start or the goal lies off the map.
    """
    if start.n_arm != robot.n_arm:
        raise InputError(f"start state has {start.n_arm} arm joints, robot {robot.name!r} has "
                         f"{robot.n_arm}")
    xy = (float(goal[0]), float(goal[1]))
    terrain.check_inside(np.array([start.x, xy[0]]), np.array([start.y, xy[1]]))
    check_goal_ground(terrain, xy)
    return xy


def at_goal(state: State, goal: tuple[float, float], radius: float) -> bool:
    """Whether ``state`` is within ``radius`` [m] of ``goal`` horizontally."""
    return bool(np.hypot(state.x - goal[0], state.y - goal[1]) <= radius)


OFF_MAP, NO_POSTURE = "off the map", "no posture"
"""Why a candidate has no child."""


def _failure(error: Exception) -> str:
    return OFF_MAP if isinstance(error, OutOfMapError) else NO_POSTURE


def integrate_each(terrain: Terrain, robot: Robot, state: State | list[State],
                   controls: np.ndarray, dt: float, start_pitch: np.ndarray | None = None
                   ) -> list[State | str]:
    """:func:`mm_fac.motion.evolution.integrate` of every control.

    From ``state``, or from ``state[i]`` for control ``i`` given a list
    (:func:`mm_fac.motion.evolution.integrate_pairs`). One batch; only when some candidate
    leaves the map (``"off the map"`` in its place) or meets ground without a posture
    (``"no posture"``) are they integrated one by one. ``start_pitch``: the starts' pitch
    [rad] if known (a list of states only).
    """
    starts = state if isinstance(state, list) else [state] * len(controls)
    try:
        if isinstance(state, list):
            return list(evolution.integrate_pairs(terrain, robot.wheels, starts,
                                                  controls, dt, start_pitch))
        return list(evolution.integrate(terrain, robot.wheels, state, controls, dt))
    except (OutOfMapError, PostureError):
        pass
    out: list[State | str] = []
    for start, u in zip(starts, controls, strict=True):
        try:
            out.append(evolution.integrate(terrain, robot.wheels, start, u[None], dt)[0])
        except (OutOfMapError, PostureError) as error:
            out.append(_failure(error))
    return out
