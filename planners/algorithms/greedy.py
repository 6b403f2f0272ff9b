"""The greedy incremental planner of the paper (section 5, Fig. 4): ``planner = "greedy"``.

From the current state: expand it (:mod:`planners.algorithms.expansion`: stable candidate controls
on the fine grid, one step of the evolution model each), score every child with the metric (eq. 35
for ``fac``), keep the best, repeat until the goal region is reached. One step deep: it never backs
up (the search of :mod:`planners.algorithms.search` does). Forward only by default, as in the
paper (``v_min`` resolves to 0, :func:`planners.algorithms.config.default_v_min`); ``reverse =
true`` or a ``v_min < 0`` lets it reverse, ``d`` then measured from the look-ahead point behind
a reversing child.

It always ends, with a status: ``reached``, ``no_feasible_control`` (no stable control of the
current state keeps the velocity and joint limits), ``max_steps``, ``out_of_map`` (every child
leaves the map) or ``timeout``: ``time_limit`` [s] from the call has passed, or the next step
would end past it (the mean step so far), and the path so far is returned. The clock is a
safety net beyond the paper, which bounds the run by its steps alone: below ``time_limit`` the
run is the paper's, step for step, and deterministic for a seed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mm_fac.motion.state import State
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain
from planners.algorithms.clock import plan_clock
from planners.algorithms.config import PlannerConfig, resolve_v_min
from planners.algorithms.expansion import Evaluator, at_goal, checked_problem

STATUSES = ("reached", "no_feasible_control", "max_steps", "out_of_map", "timeout")
"""How a greedy run ends."""

__all__ = ["STATUSES", "Progress", "plan"]


Progress = Callable[[int, float, float | None], None]
"""Called after each step with (step, distance left [m], normalised FAC of the new state)."""


def plan(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
         config: PlannerConfig | None = None, progress: Progress | None = None,
         metadata: dict[str, Any] | None = None) -> Trajectory:
    """Plan from ``start`` to the goal region around ``goal`` = (x, y) [m].

    Returns the :class:`Trajectory` (status in ``metadata["status"]``, and the reason in
    ``metadata["message"]``). Never loops forever: at most ``config.max_steps`` steps, and
    within ``config.time_limit`` [s] of the call (status ``timeout``).
    """
    began = plan_clock()  # the budget holds from here (numba's kernels loaded)
    config = resolve_v_min(robot, config or PlannerConfig(), "greedy")  # forward by default
    deadline = began + config.time_limit
    contact = config.contact
    goal = checked_problem(robot, terrain, start, goal)
    evaluator = Evaluator(robot, terrain, goal, config)
    metric, grid = evaluator.metric, evaluator.grid

    current = evaluator.child(start)
    states, maps, controls, counts = [start], [current.smap], [], [current.fac]
    status, message = "max_steps", f"no goal within {config.max_steps} steps"
    stepping = time.perf_counter()
    for step in range(config.max_steps):
        if at_goal(current.state, goal, config.goal_radius):
            status, message = "reached", f"goal reached in {step} steps"
            break
        now = time.perf_counter()
        if now >= deadline or (step and now + (now - stepping) / step >= deadline):
            status = "timeout"  # the next step would end past it
            left = math.hypot(goal[0] - current.state.x, goal[1] - current.state.y)
            message = (f"time limit {config.time_limit:g} s reached after {step} steps; the "
                       f"path so far ends {left:.2f} m from the goal")
            break
        expansion = evaluator.expand(current, seed=config.seed + step)
        if expansion.controls.shape[0] == 0:
            status = "no_feasible_control"
            message = (f"no stable control within the velocity limits at step {step}, state "
                       f"x={current.state.x:.3f} m, y={current.state.y:.3f} m, heading="
                       f"{current.state.heading:.3f} rad, v={current.state.v:.3f} m/s"
                       + ("" if config.reverses else "; forward only (v_min = "
                          f"{config.v_min:g} m/s)"))
            break
        if not expansion.children:
            status, message = "out_of_map", f"every candidate leaves the map at step {step}"
            break
        children = expansion.children
        if evaluator.grounds:  # terrain_sigma: FAC 0 on an envelope ground is a dead end
            children = [(u, c) for u, c in children if c.fac]
            if not children:
                status = "no_feasible_control"
                message = (f"every child at step {step} has FAC 0 on the ground within "
                           f"terrain_sigma = {config.terrain_sigma:g} standard deviations")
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
        if at_goal(current.state, goal, config.goal_radius):
            status, message = "reached", f"goal reached in {config.max_steps} steps"
    controls.append(evaluator.final_control(current))
    planning_seconds = time.perf_counter() - began
    counts = [evaluator.count(m) if c is None else c for m, c in zip(maps, counts, strict=True)]
    meta = {
        "status": status, "message": message, "planner": "greedy",
        "metric": config.metric,
        "planner_config": config.as_dict(), "start": [start.x, start.y, start.heading],
        "goal": list(goal), "planning_seconds": planning_seconds, "steps": len(states) - 1,
    }
    meta.update(metadata or {})
    times = np.arange(len(states)) * config.dt
    return record_trajectory(robot, terrain, states, np.array(controls), times, grid, contact,
                             metadata=meta, maps=maps, counts=counts)
