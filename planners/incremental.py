"""The greedy incremental planner of the paper (section 5, Fig. 4).

From the current state: draw candidate controls from the metric's feasible set on the fine
grid (never a coarse sub-grid: thin feasible sets, see mm_fac.conventions), integrate the
evolution model (eq. 16 with the unicycle of mm_fac.conventions, plus the arm) for ``dt`` with
each, score every child with the metric (eq. 35 for ``fac``), keep the best, repeat until the
goal region is reached.

It always ends, with a status: ``reached``, ``no_feasible_control`` (no stable control of the
current state keeps the velocity and joint limits), ``max_steps`` or
``out_of_map`` (every child leaves the map).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from mm_fac import evolution, fac
from mm_fac.constraints import Constraints
from mm_fac.contact import ContactModel
from mm_fac.errors import InputError, OutOfMapError
from mm_fac.fac import AccelerationGrid
from mm_fac.measures import (
    default_grid,
    flat_ground_fac,
    flat_ground_tipover,
    record_trajectory,
)
from mm_fac.robot import Robot
from mm_fac.stability import StabilityMap, stability_map, stability_maps
from mm_fac.state import State
from mm_fac.terrain import Terrain
from mm_fac.trajectory import Trajectory
from planners.metrics import Child, Metric, get_metric, lookahead_point, surface_distance

STATUSES = ("reached", "no_feasible_control", "max_steps", "out_of_map")


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the incremental planner.

    Attributes
    ----------
    metric : str
        ``fac``, ``distance`` or ``tipover``.
    dt : float
        Integration step [s].
    candidates : int
        Candidate controls per step, spread over the feasible set.
    max_steps : int
        Step budget.
    goal_radius : float
        Goal region radius (horizontal) [m].
    v_min, v_max : float
        Speed limits along the chassis axis [m/s].
    heading_rate_max : float
        ``|heading_rate|`` limit [rad/s].
    arm_brake_accel : float
        Deceleration [rad/s^2] an arm joint is assumed to brake with, to stop before its
        position limit (see :func:`limit_rows`).
    lookahead : float
        Horizon [s] of the point the distance ``d`` is measured from (see
        :mod:`planners.metrics`); 0 is the paper's ``d`` of the child itself.
    grid_points : int
        Points per axis of the acceleration grid (mm_fac.conventions: 100).
    seed : int
        Seed of the candidate draw (the planner is deterministic given it).
    contact : ContactModel
        Contact model, friction and cut-off.
    """

    metric: str = "fac"
    dt: float = 0.2
    candidates: int = 24
    max_steps: int = 250
    goal_radius: float = 0.25
    v_min: float = 0.0
    v_max: float = 1.0
    heading_rate_max: float = 1.0
    lookahead: float = 1.0
    arm_brake_accel: float = 10.0
    grid_points: int = 100
    seed: int = 0
    contact: ContactModel = field(default_factory=ContactModel)

    def __post_init__(self) -> None:
        get_metric(self.metric)
        checks = (("dt", self.dt > 0), ("candidates", self.candidates >= 1),
                  ("max_steps", self.max_steps >= 1), ("goal_radius", self.goal_radius > 0),
                  ("v_max", self.v_max > self.v_min), ("heading_rate_max",
                                                       self.heading_rate_max > 0),
                  ("grid_points", self.grid_points >= 2), ("lookahead", self.lookahead >= 0),
                  ("arm_brake_accel", self.arm_brake_accel > 0), ("seed", self.seed >= 0))
        for name, ok in checks:
            if not ok:
                raise InputError(f"planner setting {name} is out of range: "
                                 f"{getattr(self, name)!r}")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        out = asdict(self)
        out["contact"] = self.contact.as_dict()
        return out


Progress = Callable[[int, float, float | None], None]
"""Called after each step with (step, distance left [m], normalised FAC of the new state)."""


def limit_rows(robot: Robot, state: State, config: PlannerConfig) -> Constraints:
    """Velocity and joint limits after one step as rows ``G u <= h`` (exact: linear in u).

    ``v_min <= v + vdot dt <= v_max``, ``|heading_rate + heading_accel dt| <= max`` and, for
    a free arm, ``|phi_dot + phi_ddot dt| <= limit`` and the joint able to stop before its
    position limit: ``phi' + phi_dot' * limit / (2 a) <= upper`` (and the mirror for
    ``lower``), with ``phi'``, ``phi_dot'`` after the step and ``a = arm_brake_accel`` — a
    linear, conservative form of ``phi_dot'^2 / (2 a) <= upper - phi'`` valid for
    ``|phi_dot'| <= limit``.
    """
    dt = config.dt
    n_controls = 2 + robot.n_arm
    rows, bounds, names = [], [], []

    def add(column: int, coefficient: float, upper: float, lower: float, what: str) -> None:
        row = np.zeros(n_controls)
        row[column] = coefficient
        rows.extend([row, -row])
        bounds.extend([upper, -lower])
        names.extend([f"{what} <= max", f"{what} >= min"])

    add(0, dt, config.v_max - state.v, config.v_min - state.v, "v after the step")
    add(1, dt, config.heading_rate_max - state.heading_rate,
        -config.heading_rate_max - state.heading_rate, "heading_rate after the step")
    for j in range(robot.n_arm):
        joint = robot.arm_joint_names[j]
        rate, angle = state.arm_rates[j], state.arm_angles[j]
        limit = robot.arm_velocity_limit[j]
        add(2 + j, dt, limit - rate, -limit - rate, f"{joint} rate after the step")
        brake = limit / (2.0 * config.arm_brake_accel)
        row = np.zeros(n_controls)
        row[2 + j] = 0.5 * dt**2 + dt * brake
        rows.extend([row, -row])
        reach = angle + rate * dt
        bounds.extend([robot.arm_upper[j] - reach - rate * brake,
                       reach - rate * brake - robot.arm_lower[j]])
        names.extend([f"{joint} stops before its upper limit",
                      f"{joint} stops before its lower limit"])
    return Constraints(np.array(rows), np.array(bounds), tuple(names))


def candidate_rows(robot: Robot, metric: Metric, current: Child, config: PlannerConfig
                   ) -> Constraints:
    """The metric's feasible set at ``current`` intersected with the limits after one step."""
    return metric.candidate_set(current.smap) & limit_rows(robot, current.state, config)


class _Evaluator:
    """Builds children (stability map, FAC, tip-over) for one planning run."""

    def __init__(self, robot: Robot, terrain: Terrain, goal: tuple[float, float],
                 metric: Metric, grid: AccelerationGrid, contact: ContactModel,
                 lookahead: float):
        self.robot, self.terrain, self.goal = robot, terrain, goal
        self.lookahead = lookahead
        self.metric, self.grid, self.contact = metric, grid, contact
        self.flat_fac = flat_ground_fac(robot, grid, contact)
        self.flat_tip = flat_ground_tipover(robot, grid, contact)

    def count(self, smap: StabilityMap) -> int:
        return smap.fac(self.grid)

    def child(self, state: State, smap: StabilityMap | None = None) -> Child:
        if smap is None:
            smap = stability_map(self.robot, self.terrain, state, self.contact)
        count, normalized = None, None
        if self.metric.needs_fac:
            count = self.count(smap)
            normalized = count / self.flat_fac if self.flat_fac else 0.0
        tip = None
        if self.metric.needs_tipover:
            margin = smap.tipover_margin(np.zeros(smap.n_controls))
            tip = margin / self.flat_tip if self.flat_tip else 0.0
        origin = lookahead_point(state, self.lookahead, self.terrain.bounds)
        return Child(state, smap, surface_distance(self.terrain, origin, self.goal),
                     count, normalized, tip)


def plan(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
         config: PlannerConfig | None = None, progress: Progress | None = None,
         metadata: dict[str, Any] | None = None) -> Trajectory:
    """Plan from ``start`` to the goal region around ``goal`` = (x, y) [m].

    Returns the :class:`Trajectory` (status in ``metadata["status"]``, and the reason in
    ``metadata["message"]``). Never loops forever: at most ``config.max_steps`` steps.
    """
    config = config or PlannerConfig()
    contact = config.contact
    if start.n_arm != robot.n_arm:
        raise InputError(f"start state has {start.n_arm} arm joints, robot {robot.name!r} has "
                         f"{robot.n_arm}")
    goal = (float(goal[0]), float(goal[1]))
    terrain.check_inside(np.array([start.x, goal[0]]), np.array([start.y, goal[1]]))
    metric = get_metric(config.metric)
    grid = default_grid(robot, points=config.grid_points)
    evaluator = _Evaluator(robot, terrain, goal, metric, grid, contact, config.lookahead)
    began = time.perf_counter()

    current = evaluator.child(start)
    states, maps, controls, counts = [start], [current.smap], [], [current.fac]
    status, message = "max_steps", f"no goal within {config.max_steps} steps"
    for step in range(config.max_steps):
        if _at_goal(current.state, goal, config.goal_radius):
            status, message = "reached", f"goal reached in {step} steps"
            break
        rows = candidate_rows(robot, metric, current, config)
        candidates = fac.sample_feasible(rows.G, rows.h, grid, config.candidates,
                                         seed=config.seed + step)
        if candidates.shape[0] == 0:
            status = "no_feasible_control"
            message = (f"no stable control within the velocity limits at step {step}, state "
                       f"x={current.state.x:.3f} m, y={current.state.y:.3f} m, heading="
                       f"{current.state.heading:.3f} rad, v={current.state.v:.3f} m/s")
            break
        try:
            next_states = evolution.integrate(terrain, robot.wheel_offsets, current.state,
                                              candidates, config.dt)
        except OutOfMapError:
            next_states = _integrate_each(terrain, robot, current.state, candidates, config.dt)
        # the limits hold by construction (linear rows of the candidate set, exact for a step)
        options = [(u, s) for u, s in zip(candidates, next_states, strict=True) if s is not None]
        if not options:
            status, message = "out_of_map", f"every candidate leaves the map at step {step}"
            break
        children = []
        try:
            smaps = stability_maps(robot, terrain, [s for _, s in options], contact)
            children = [(u, evaluator.child(s, m))
                        for (u, s), m in zip(options, smaps, strict=True)]
        except OutOfMapError:
            for u, s in options:
                try:
                    children.append((u, evaluator.child(s)))
                except OutOfMapError:
                    continue
        if not children:
            status, message = "out_of_map", f"every candidate leaves the map at step {step}"
            break
        scores = [metric.score(c) for _, c in children]
        best_u, current = children[int(np.argmax(scores))]
        controls.append(best_u)
        states.append(current.state)
        maps.append(current.smap)
        counts.append(current.fac)
        if progress is not None:
            progress(step + 1, current.distance, current.normalized_fac)
    else:
        if _at_goal(current.state, goal, config.goal_radius):
            status, message = "reached", f"goal reached in {config.max_steps} steps"
    controls.append(_final_control(robot, current, metric, grid, config))
    planning_seconds = time.perf_counter() - began
    counts = [evaluator.count(m) if c is None else c for m, c in zip(maps, counts, strict=True)]
    meta = {
        "status": status, "message": message, "planner": "incremental",
        "metric": config.metric,
        "planner_config": config.as_dict(), "start": [start.x, start.y, start.heading],
        "goal": list(goal), "planning_seconds": planning_seconds, "steps": len(states) - 1,
    }
    meta.update(metadata or {})
    times = np.arange(len(states)) * config.dt
    return record_trajectory(robot, terrain, states, np.array(controls), times, grid, contact,
                             metadata=meta, maps=maps, counts=counts)


def _final_control(robot: Robot, current: Child, metric: Metric, grid: AccelerationGrid,
                   config: PlannerConfig) -> np.ndarray:
    """The last state's row: its smallest (grid-scaled) stable control.

    Within the velocity limits if possible, else any stable one; zero if it has none.
    """
    for rows in (candidate_rows(robot, metric, current, config),
                 metric.candidate_set(current.smap)):
        options = fac.sample_feasible(rows.G, rows.h, grid, 4 * config.candidates,
                                      seed=config.seed)
        if options.shape[0]:
            scale = np.asarray(grid.upper) - np.asarray(grid.lower)
            return options[int(np.argmin(np.linalg.norm(options / scale, axis=1)))]
    return np.zeros(current.smap.n_controls)


def _at_goal(state: State, goal: tuple[float, float], radius: float) -> bool:
    return bool(np.hypot(state.x - goal[0], state.y - goal[1]) <= radius)


def _integrate_each(terrain: Terrain, robot: Robot, state: State, candidates: np.ndarray,
                    dt: float) -> list[State | None]:
    """Integrate candidates one by one, ``None`` for those that leave the map."""
    out: list[State | None] = []
    for u in candidates:
        try:
            out.append(evolution.integrate(terrain, robot.wheel_offsets, state, u[None], dt)[0])
        except OutOfMapError:
            out.append(None)
    return out
