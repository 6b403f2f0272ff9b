"""Anytime best-first search over stable controls on a state lattice: ``planner = "search"``.

The greedy planner of the paper (:mod:`planners.algorithms.greedy`) keeps one child per step and
never backs up; on curved ground it walks into states with FAC 0. This planner grows a tree
over the same evolution model and the same stable-control sampling
(:meth:`planners.algorithms.expansion.Evaluator.expand`) and keeps every alternative:

- **Nodes** are states; a node's children are the states ``hold_steps`` steps of ``dt`` later under
  each of its ``children`` (default ``candidates``) stable controls, drawn on the fine grid from the
  metric's feasible set within the velocity and joint limits: a quarter slow (turning on the spot,
  braking), with a free arm a quarter with the arm kept calm, the rest from the whole set
  (:meth:`planners.algorithms.expansion.Evaluator.candidates`). A control is held only while it
  stays in the stable set of every state it passes, and every state passed is part of the path.
  Children with FAC 0, or a normalised FAC below ``min_fac`` anywhere on the way, are dead ends and
  are dropped at once, so every state of a returned path has FAC > 0 and its applied control in its
  stable set.
- **Lazy children** (``lazy``, the default; lazy weighted A*, Cohen, Phillips & Likhachev 2014):
  expanding a node only draws its candidate controls (cheap: its stability map is known); each
  waits on the frontier at the parent's cost plus ``hold_steps`` of the parent's step cost,
  ordered from where it is bound to go (:func:`predicted_state`, flat-ground kinematics), and is
  followed by the evolution model and measured when it comes first, with the next few deferred
  ones (:data:`LAZY_BATCH`, one batch of posture solves and maps): a node's children cost
  a posture solve and a map each only when the search wants them, a few per node instead of
  ``children``. A measured child is then judged, priced and placed as an eager one is.
  ``lazy = false`` measures every child as its parent is expanded.
- **Cost** of a path: the sum over its steps of ``dt (1 + stability_weight (1 / s - 1))``
  [s], ``s`` the child's normalised FAC (metric ``fac``) or tip-over margin (``tipover``),
  clipped to ``[STABILITY_FLOOR, 1]``, ``s = 1`` for ``distance``: the duration, plus a
  penalty that grows without bound as the state nears FAC 0 (with the default weight 0.2: 0.2
  dt at half the flat-ground FAC, 1.8 dt at a tenth), so that the least FAC along the path
  counts, not only its mean.
- **Bound**: ``h = max(0, |goal - (x, y)| - goal_radius) / max(v_max, -v_min)`` [s], a lower
  bound of the remaining cost (every step costs at least ``dt`` and moves at most ``|v| dt``,
  forward or in reverse).
- **Order**: weighted A*, ``f = g + heuristic_weight max(h, T + c)``, ``c`` the coarse cost-to-go
  around ground the robot cannot stand on (:mod:`planners.algorithms.cost_to_go`, hybrid A*'s
  second heuristic, exact within ``guide_radius`` of the start, the straight line beyond;
  ``guide_cell = 0`` leaves it out) at the point the state reaches after ``T``
  [s] at constant speed and heading rate (:func:`planners.algorithms.metrics.lookahead_point`;
  ``T = lookahead``, shorter where the goal is nearer than ``v lookahead``): a state heading the
  wrong way, too slowly, or at a wall, looks ahead to a worse place (a reversing state looks
  behind it); plus ``turn_weight`` times the time to turn towards where ``c`` leads (at rest, a
  state facing away from the goal sees no worse place ahead), or, when the search reverses
  (``v_min < 0``), the lesser of turning to face it and turning to back towards it. ``c`` is
  informed, not admissible: it orders, the bound ``h`` prunes.
- **Reverse** (``v_min < 0``, the default for a robot whose drive reverses,
  :func:`planners.algorithms.config.resolve_v_min`): the gear change is an ordinary control,
  the speed passing through 0 (one of the slow candidates); a node's other children keep its
  direction of travel (:meth:`planners.algorithms.expansion.Evaluator.candidates`); the
  lattice's speed cells are symmetric about 0. A step in reverse costs what one forward does:
  a start facing away from the goal may back all the way there.
- **Pruning** (hybrid A*): one node per lattice cell of ``(x, y, heading, v, heading rate,
  arm angles, arm rates)``, the cheapest seen; a child entering a cell held by a cheaper node
  is dropped. A child in its parent's own cell (a step shorter than a cell) is kept without
  taking the cell, for up to :data:`MAX_DWELL` expansions in a row.
- **Anytime, raising the floor** (the default, ``floor_step`` 0.02, metric ``fac``): after the
  first path the search plans again with a floor (``min_fac``) halfway between the incumbent's
  least normalised FAC and the start's (no path's floor can exceed its start's), keeps each
  path it finds and halves the rise after a search that finds none (within the lattice, or
  within :data:`ATTEMPT_BUDGET` times the first path's expansions), until the rise is below
  ``floor_step``, ``time_limit``, ``max_expansions`` or Ctrl-C. The objective is
  lexicographic: first the least normalised FAC along the path (to ``floor_step``), then the
  cost. On the default study's pairs (cwc model) the first path's least FAC was often half the
  greedy planner's; the raised floors cost a few tenths of a second of duration.
- **Anytime on the cost** (``floor_step = 0``, or the ``tipover`` and ``distance`` metrics;
  anytime weighted A*, Hansen and Zhou 2007): after the first path the search goes on with the
  same order, dropping every node with ``g + h`` at least the incumbent's cost, until
  ``time_limit``, ``max_expansions``, Ctrl-C, or an empty open list (then the incumbent is the
  cheapest path within the lattice). ``first_solution`` stops at the first path either way.

Every search ends within ``time_limit`` [s] of the call to :func:`plan` (the guide, the walls'
check and every floor share one deadline; :mod:`planners.algorithms.clock`), whatever the
distance to the goal. It ends with a status (:data:`STATUSES`): ``reached`` (the best path
found; why it stopped is ``metadata["stopped_by"]``: ``floor`` when no higher floor was found,
``time_limit``, ...), ``timeout`` (no path yet: the partial path closest to the goal),
``exhausted`` (every stable path within the lattice's resolution and ``max_steps`` was tried;
or, before any expansion, unknown ground of a map walls the goal off, ``stopped_by =
"walled_off"``: :mod:`planners.algorithms.walls`), ``start_unstable`` (the start has FAC 0, or
less than ``min_fac``), ``out_of_map`` (every child left the map), ``interrupted`` (Ctrl-C
before any path: the closest partial path). Deterministic for a seed when stopped by anything
but the wall clock (and when the guide was not: ``metadata["guide_stopped_by"]`` is ``None``).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mm_fac.motion.state import State
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain
from planners.algorithms.clock import plan_clock
from planners.algorithms.config import PlannerConfig, resolve_v_min
from planners.algorithms.cost_to_go import CostToGo
from planners.algorithms.expansion import Evaluator, at_goal, checked_problem
from planners.algorithms.metrics import Child, lookahead_point
from planners.algorithms.walls import walled_off

STABILITY_FLOOR = 0.01
"""Least normalised stability in the step cost (a state at 1 % of flat ground's FAC costs as
much as one at 0.5 %)."""

ATTEMPT_BUDGET = 3.0
"""A search at a raised floor gets at most this many times the first path's expansions (and
at least :data:`MIN_ATTEMPT_EXPANSIONS`): one that finds no path by then counts as failed, and
the rise is halved. A budget of expansions, not seconds: the floors repeat for a seed."""

MIN_ATTEMPT_EXPANSIONS = 20
"""Least expansions of a search at a raised floor."""

LAZY_BATCH = 4
"""Deferred children evaluated together (``lazy``): the best ones on the frontier, in one
batch of posture solves and maps (a batch costs little more than one)."""

MAX_DWELL = 4
"""Steps a path may stay within one lattice cell: a step (``v dt``) can be shorter than a
cell, and its child would otherwise be dropped as a costlier copy of its parent."""

STATUSES = ("reached", "timeout", "exhausted", "start_unstable", "out_of_map", "interrupted")
"""How a search ends (see the module docstring)."""

Progress = Callable[[int, float, float | None], None]
"""Called after each expansion with (expansions, best distance to the goal so far [m], least
normalised FAC along the best path so far)."""


@dataclass
class Node:
    """A state of the search tree.

    Attributes
    ----------
    child : Child
        The state with its stability map and measures.
    parent : int
        Index of the parent node (-1 for the start).
    control : np.ndarray or None
        Control applied at the parent to reach this node (None for the start).
    cost : float
        Path cost ``g`` from the start [s].
    depth : int
        Steps from the start.
    least_fac : float
        Least normalised FAC along the path from the start.
    dwell : int
        Consecutive expansions this node's path has stayed in one lattice cell (0: it holds
        or held its own cell).
    via : tuple of Child
        The states between the parent and this node, passed with the same control (see
        ``hold_steps``).
    """

    child: Child
    parent: int
    control: np.ndarray | None
    cost: float
    depth: int
    least_fac: float
    dwell: int = 0
    via: tuple[Child, ...] = ()


def predicted_state(state: State, control: np.ndarray, seconds: float) -> State:
    """Where ``control`` held for ``seconds`` [s] takes ``state``, on flat ground.

    Constant accelerations ``(vdot, heading_accel, arm accels)``; the unicycle moved by the
    mean speed along the mean heading (exact for a straight step; the evolution model's
    ``cos(pitch)`` and terrain are left out). Only orders deferred children (``lazy``): each
    is followed by the evolution model before it becomes a node.
    """
    vdot, accel = float(control[0]), float(control[1])
    v = state.v + vdot * seconds
    rate = state.heading_rate + accel * seconds
    mean_heading = state.heading + state.heading_rate * seconds / 2 + accel * seconds ** 2 / 8
    travel = (state.v + v) / 2 * seconds
    n_arm = state.arm_angles.size
    arm = np.asarray(control[2:2 + n_arm]) if control.size > 2 else np.zeros(n_arm)
    return State(state.x + travel * math.cos(mean_heading),
                 state.y + travel * math.sin(mean_heading),
                 state.heading + state.heading_rate * seconds + accel * seconds ** 2 / 2,
                 v, rate, state.arm_angles + state.arm_rates * seconds + arm * seconds ** 2 / 2,
                 state.arm_rates + arm * seconds)


def step_cost(child: Child, config: PlannerConfig) -> float:
    """Cost [s] of the step into ``child``: ``dt (1 + stability_weight (1 / s' - 1))``.

    ``s' = min(1, max(s, STABILITY_FLOOR))``, ``s`` the child's normalised FAC (or tip-over
    margin with the ``tipover`` metric, the metric's margin with ``ssm``, ``nesm``, ``energy``;
    1 with ``distance``).
    """
    if child.normalized_margin is not None:
        stability = child.normalized_margin
    elif child.normalized_tipover is not None:
        stability = child.normalized_tipover
    elif config.metric == "distance" or child.normalized_fac is None:
        stability = 1.0
    else:
        stability = child.normalized_fac
    stability = min(1.0, max(stability, STABILITY_FLOOR))
    return config.dt * (1.0 + config.stability_weight * (1.0 / stability - 1.0))


def time_to_go(state: State, goal: tuple[float, float], config: PlannerConfig) -> float:
    """Lower bound [s] of the remaining cost: horizontal distance past the goal radius / top speed.

    The top speed is ``max(v_max, -v_min)`` (:attr:`PlannerConfig.top_speed`): reversing
    never moves faster than that either.
    """
    distance = math.hypot(goal[0] - state.x, goal[1] - state.y) - config.goal_radius
    return max(0.0, distance) / config.top_speed


def turn_time(heading: float, direction: float, config: PlannerConfig) -> float:
    """Time [s] to turn from ``heading`` to face ``direction`` [rad] at ``heading_rate_max``.

    When the search reverses (``v_min < 0``) backing towards ``direction`` serves as well: the
    lesser of the turn to face it and the turn to face away from it.
    """
    turn = abs(math.remainder(heading - direction, 2 * math.pi))
    if config.reverses:
        turn = min(turn, math.pi - turn)
    return turn / config.heading_rate_max


def lattice_cell(state: State, config: PlannerConfig) -> tuple[int, ...]:
    """The lattice cell of ``state`` (see :class:`PlannerConfig`'s cell sizes)."""
    turns = round(state.heading / config.heading_cell)
    headings = max(1, round(2 * math.pi / config.heading_cell))
    cell = [round(state.x / config.cell_size), round(state.y / config.cell_size),
            turns % headings, round(state.v / config.speed_cell),
            round(state.heading_rate / config.rate_cell)]
    cell.extend(round(a / config.arm_cell) for a in state.arm_angles)
    cell.extend(round(r / config.arm_rate_cell) for r in state.arm_rates)
    return tuple(int(c) for c in cell)


@dataclass
class SearchStats:
    """Counters of one search (recorded in the trajectory's metadata)."""

    expansions: int = 0
    evaluated: int = 0
    nodes: int = 1
    dropped_unstable: int = 0
    dropped_by_lattice: int = 0
    dropped_by_bound: int = 0
    left_map: int = 0
    no_posture: int = 0
    at_max_steps: int = 0
    without_control: int = 0

    def as_dict(self) -> dict[str, int]:
        """JSON-ready form."""
        return dict(vars(self))


def plan(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
         config: PlannerConfig | None = None, progress: Progress | None = None,
         metadata: dict[str, Any] | None = None) -> Trajectory:
    """Search a stable path from ``start`` to the goal region around ``goal`` = (x, y) [m].

    Returns the :class:`Trajectory` (status in ``metadata["status"]``, see :data:`STATUSES`;
    the counters of the search in ``metadata["search"]``). Bounded by ``config.time_limit``
    [s] and ``config.max_expansions``; Ctrl-C returns the best path so far.

    With the ``fac`` metric and ``floor_step > 0`` (the default) the anytime phase raises
    the path's floor (module docstring): the first path, then searches with a higher
    ``min_fac``, bisecting between the incumbent's least FAC and the start's, each path found
    replacing the incumbent; ``metadata["floors"]`` lists the least FAC of each path in turn.
    """
    began = plan_clock()  # the budget holds from here: guide, walls, every floor
    config = resolve_v_min(robot, config or PlannerConfig(), "search")
    deadline = began + config.time_limit
    if config.first_solution or config.floor_step <= 0 or config.metric != "fac":
        return _search(robot, terrain, start, goal, config, progress, metadata,
                       deadline=deadline)
    goal = checked_problem(robot, terrain, start, goal)
    guide = (CostToGo(robot, terrain, start, goal, config, deadline) if config.guide_cell
             else None)
    best = _search(robot, terrain, start, goal, replace(config, first_solution=True),
                   progress, metadata, guide, deadline=deadline)
    if best.status != "reached":
        return best
    floors = [float(best.normalized_fac.min())]
    first_expansions = int(best.metadata["search"]["expansions"])
    ceiling = float(best.normalized_fac[0])  # the start is on every path: no floor above it
    solutions = list(best.metadata["solutions"])
    used = int(best.metadata["search"]["expansions"])
    stopped_by = "floor"
    rise = (ceiling - floors[-1]) / 2.0  # bisect between the incumbent's least FAC and the start's
    while rise >= config.floor_step:
        left = config.time_limit - (time.perf_counter() - began)
        if left <= 0 or (config.max_expansions and used >= config.max_expansions):
            stopped_by = "time_limit" if left <= 0 else "max_expansions"
            break
        floor = max(config.min_fac, floors[-1] + rise)
        budget = max(MIN_ATTEMPT_EXPANSIONS, int(ATTEMPT_BUDGET * first_expansions))
        if config.max_expansions:
            budget = min(budget, config.max_expansions - used)

        def counted(expansions: int, distance: float, least: float | None,
                    before: int = used) -> None:  # the expansions of every floor, in one count
            if progress is not None:
                progress(before + expansions, distance, least)

        attempt = _search(robot, terrain, start, goal, replace(
            config, first_solution=True, min_fac=floor, time_limit=left, max_expansions=budget),
            counted, metadata, guide, walls=False, deadline=deadline)  # one guide, one clock
        used += int(attempt.metadata["search"]["expansions"])
        if attempt.status == "interrupted" or attempt.metadata["stopped_by"] == "interrupted":
            stopped_by = "interrupted"
            break
        if attempt.status == "reached":
            best = attempt
            floors.append(float(best.normalized_fac.min()))
            solutions += [dict(s, floor=floor) for s in attempt.metadata["solutions"]]
            rise = (ceiling - floors[-1]) / 2.0
        elif attempt.metadata["stopped_by"] == "time_limit" or (
                config.max_expansions and used >= config.max_expansions):
            stopped_by = "time_limit" if attempt.metadata["stopped_by"] == "time_limit" \
                else "max_expansions"
            break
        else:  # no path at that floor (within the lattice, or its budget): half the rise
            rise /= 2.0
    best.metadata.update(
        stopped_by=stopped_by, floors=floors, solutions=solutions,
        planning_seconds=time.perf_counter() - began,
        message=(f"goal reached: least normalised FAC {floors[-1]:.3f} after {len(floors)} "
                 f"floor(s) ({', '.join(f'{f:.3f}' for f in floors)}), cost "
                 f"{best.metadata['cost']:.3f} s; stopped by {stopped_by}"))
    best.metadata["search"] = dict(best.metadata["search"], expansions_all_floors=used)
    return best


def _search(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
            config: PlannerConfig, progress: Progress | None,
            metadata: dict[str, Any] | None, guide: CostToGo | None = None,
            walls: bool = True, deadline: float | None = None) -> Trajectory:
    """One anytime weighted A* (the module docstring), at ``config.min_fac``.

    ``guide``: the cost-to-go map of an earlier search of the same problem (it grows as it is
    asked), else a new one. ``walls``: test first whether unknown ground walls the goal off
    (:func:`planners.algorithms.walls.walled_off`; a search at a raised floor follows one
    that reached the goal, and skips it). ``deadline``: ``time.perf_counter()`` [s] it ends by
    (default: ``config.time_limit`` from this call), shared with the guide.
    """
    began = plan_clock()
    deadline = began + config.time_limit if deadline is None else deadline
    goal = checked_problem(robot, terrain, start, goal)
    evaluator = Evaluator(robot, terrain, goal, config, always_count=True, surface=False)
    if guide is None and config.guide_cell:
        guide = CostToGo(robot, terrain, start, goal, config, deadline)
    unguided = 0.0 if guide is None else guide(start.x, start.y)
    unguided = unguided if math.isfinite(unguided) else 0.0  # added where the guide is inf

    def order(state: State, cost: float) -> float:
        bound = time_to_go(state, goal, config)
        direction = math.atan2(goal[1] - state.y, goal[0] - state.x)
        if guide is not None:
            distance = math.hypot(goal[0] - state.x, goal[1] - state.y)
            horizon = min(config.lookahead, distance / max(abs(state.v), 1e-6))
            x, y = lookahead_point(state, horizon, terrain.bounds)
            ahead = horizon + guide(x, y)
            bound = max(bound, ahead) if math.isfinite(ahead) else bound + unguided
            if config.turn_weight:
                descent = guide.descent(state.x, state.y)
                direction = direction if math.isnan(descent) else descent
        return cost + config.heuristic_weight * (
            bound + config.turn_weight * turn_time(state.heading, direction, config))

    stats = SearchStats()
    solutions: list[dict[str, float]] = []

    root = evaluator.child(start)
    nodes = [Node(root, -1, None, 0.0, 0, float(root.normalized_fac or 0.0))]
    best_goal: int | None = None
    closest = 0
    status, stopped_by, message = "exhausted", "exhausted", ""
    walled: int | None = None
    if not root.fac or nodes[0].least_fac < config.min_fac:
        status = stopped_by = "start_unstable"
        message = (f"the start has FAC {root.fac} (normalised {nodes[0].least_fac:.4f}, "
                   f"required > 0 and >= min_fac {config.min_fac})")
    elif at_goal(start, goal, config.goal_radius):
        best_goal, stopped_by, message = 0, "start_at_goal", "the start is in the goal region"
    elif walls and (wall := walled_off(robot, terrain, start, goal,
                                       config.goal_radius)) is not None:
        stopped_by, message = "walled_off", wall.message  # status exhausted: no path exists
        walled = wall.unknown_cells
    else:
        cells: dict[tuple[int, ...], int] = {lattice_cell(start, config): 0}
        frontier: list[tuple[float, int]] = [(order(start, 0.0), 0)]

        def horizontal(index: int) -> float:
            state = nodes[index].child.state
            return math.hypot(goal[0] - state.x, goal[1] - state.y)

        def incumbent() -> float:
            return math.inf if best_goal is None else nodes[best_goal].cost

        expanding = time.perf_counter()  # the set-up (cost-to-go, the root) is not an expansion
        rounds = 0  # expansions and batches of deferred children: the loop's turns
        # (parent node, control, its bound: guessed cost + time to go) not yet followed
        deferred: list[tuple[int, np.ndarray, float]] = []
        try:
            while True:
                if not frontier:
                    stopped_by = "exhausted"
                    break
                now = time.perf_counter()
                if now >= deadline or (rounds and now + (now - expanding) / rounds >= deadline):
                    stopped_by = "time_limit"  # the next expansion would end past it
                    break
                if config.max_expansions and stats.expansions >= config.max_expansions:
                    stopped_by = "max_expansions"
                    break
                _, index = heapq.heappop(frontier)
                rounds += 1
                if index < 0:  # deferred children: the best few, evaluated in one batch
                    batch = [-index - 1]
                    while (len(batch) < LAZY_BATCH and frontier and frontier[0][1] < 0):
                        batch.append(-heapq.heappop(frontier)[1] - 1)
                    lanes = [deferred[k] for k in batch if deferred[k][2] < incumbent()]
                    stats.dropped_by_bound += len(batch) - len(lanes)  # a path came since
                    if not lanes:
                        continue
                    expansion = evaluator.follow([nodes[i].child for i, _, _ in lanes],
                                                 np.array([u for _, u, _ in lanes]),
                                                 config.hold_steps)
                    parents = [lanes[k][0] for k in expansion.kept]
                    stats.evaluated += len(lanes)
                else:
                    node = nodes[index]
                    state = node.child.state
                    home = lattice_cell(state, config)
                    if not node.dwell and cells.get(home) != index:
                        continue  # a cheaper node took its cell after it was queued
                    if node.cost + time_to_go(state, goal, config) >= incumbent():
                        stats.dropped_by_bound += 1
                        continue
                    if node.depth >= config.max_steps:
                        stats.at_max_steps += 1
                        continue
                    seed = config.seed + stats.expansions
                    n = config.children or config.candidates
                    stats.expansions += 1
                    if config.lazy:  # the children wait, ordered where they are bound to go
                        controls = evaluator.candidates(node.child, seed, n, varied=True,
                                                        config=evaluator.held(config.hold_steps))
                        stats.without_control += controls.shape[0] == 0
                        guess = node.cost + config.hold_steps * step_cost(node.child, config)
                        for u in controls:
                            ahead = predicted_state(state, u, config.hold_steps * config.dt)
                            there = lattice_cell(ahead, config)
                            holder = cells.get(there)
                            if there != home and holder is not None \
                                    and nodes[holder].cost <= guess:
                                stats.dropped_by_lattice += 1
                                continue
                            bound = guess + time_to_go(ahead, goal, config)
                            if bound >= incumbent():
                                stats.dropped_by_bound += 1
                                continue
                            deferred.append((index, u, bound))
                            heapq.heappush(frontier, (order(ahead, guess), -len(deferred)))
                        if progress is not None:
                            shown = closest if best_goal is None else best_goal
                            progress(stats.expansions, horizontal(closest),
                                     nodes[shown].least_fac)
                        continue
                    expansion = evaluator.expand(node.child, seed=seed, varied=True,
                                                 hold=config.hold_steps, n=n)
                    parents = [index] * len(expansion.children)
                    stats.evaluated += expansion.controls.shape[0]
                    stats.without_control += expansion.controls.shape[0] == 0
                stats.left_map += expansion.left_map
                stats.no_posture += expansion.no_posture
                stats.dropped_unstable += expansion.unstable_via
                for (control, last), passed, parent in zip(expansion.children, expansion.via,
                                                           parents, strict=True):
                    node = nodes[parent]
                    home = lattice_cell(node.child.state, config)
                    way = _until_goal([*passed, last], goal, config.goal_radius)
                    child, via = way[-1], tuple(way[:-1])
                    fac_on_way = [float(c.normalized_fac or 0.0) for c in way]
                    normalized = min(fac_on_way)
                    if not child.fac or normalized < config.min_fac:
                        stats.dropped_unstable += 1
                        continue
                    cost = node.cost + sum(step_cost(c, config) for c in way)
                    cell = lattice_cell(child.state, config)
                    holder = cells.get(cell)
                    dwell = 0
                    if cell == home and node.dwell < MAX_DWELL:
                        dwell = node.dwell + 1  # a short step: it may stay, not take the cell
                    elif holder is not None and nodes[holder].cost <= cost:
                        stats.dropped_by_lattice += 1
                        continue
                    nodes.append(Node(child, parent, control, cost, node.depth + len(way),
                                      min(node.least_fac, normalized), dwell, via))
                    new = len(nodes) - 1
                    if not dwell:
                        cells[cell] = new
                    stats.nodes += 1
                    if horizontal(new) < horizontal(closest):
                        closest = new
                    if at_goal(child.state, goal, config.goal_radius):
                        if cost < incumbent():
                            best_goal = new
                            solutions.append({"seconds": time.perf_counter() - began,
                                              "cost": cost, "expansions": stats.expansions})
                        continue
                    remaining = time_to_go(child.state, goal, config)
                    if cost + remaining >= incumbent():
                        stats.dropped_by_bound += 1
                        continue
                    heapq.heappush(frontier, (order(child.state, cost), new))
                if progress is not None and index >= 0:  # once per expansion
                    shown = closest if best_goal is None else best_goal
                    progress(stats.expansions, horizontal(closest), nodes[shown].least_fac)
                if best_goal is not None and config.first_solution:
                    stopped_by = "first_solution"
                    break
        except KeyboardInterrupt:
            stopped_by = "interrupted"
        if best_goal is not None:
            message = (f"goal reached: cost {nodes[best_goal].cost:.3f} s after "
                       f"{len(solutions)} improving path(s); stopped by {stopped_by}")
        elif stopped_by == "time_limit" or stopped_by == "max_expansions":
            status = "timeout"
            message = (f"no path within {stopped_by.replace('_', ' ')} "
                       f"({stats.expansions} expansions); the partial path ends "
                       f"{horizontal(closest):.2f} m from the goal")
        elif stopped_by == "interrupted":
            status = "interrupted"
            message = (f"interrupted after {stats.expansions} expansions; the partial path "
                       f"ends {horizontal(closest):.2f} m from the goal")
        elif stats.nodes == 1 and stats.left_map:
            status = "out_of_map"
            message = "every candidate of the start leaves the map"
        elif stats.nodes == 1 and stats.without_control:
            message = ("the start is stable (FAC > 0) but none of its stable controls keeps "
                       "the limits (v_min <= v <= v_max, heading rate, drive, joints) after a "
                       "step: e.g. at rest facing up a slope it can only roll back, below v_min"
                       + ("" if config.reverses else f" = {config.v_min:g} m/s: reversing "
                          "is off (reverse = false or --no-reverse, a v_min >= 0, or a drive "
                          "that does not reverse)"))
        else:
            message = (f"no stable path within the lattice's resolution: {stats.expansions} "
                       f"expansions, {stats.nodes} nodes, {stats.dropped_unstable} children "
                       f"with FAC 0 or below min_fac, {stats.no_posture} without a posture, "
                       f"{stats.left_map} off the map, "
                       f"{stats.at_max_steps} at max_steps, {stats.without_control} "
                       f"without a stable control within the limits")
    if best_goal is not None:
        status = "reached"
    path = _path(nodes, closest if best_goal is None else best_goal)
    return _record(robot, terrain, start, goal, config, evaluator, path, {
        "status": status, "message": message, "stopped_by": stopped_by,
        "planning_seconds": time.perf_counter() - began, "cost": nodes[path[-1]].cost,
        "guide_seconds": 0.0 if guide is None else guide.seconds,  # settling, all floors
        "guide_cells": 0 if guide is None else guide.tested,
        "guide_maps": 0 if guide is None else guide.mapped,
        "guide_stopped_by": None if guide is None else guide.stopped_by,
        "search": stats.as_dict(), "solutions": solutions,
        **({} if walled is None else {"walled_off_unknown_cells": walled}),
        **(metadata or {})}, nodes)


def _path(nodes: list[Node], last: int) -> list[int]:
    """Node indices from the start to ``last``."""
    path = [last]
    while nodes[path[-1]].parent >= 0:
        path.append(nodes[path[-1]].parent)
    return path[::-1]


def _until_goal(way: list[Child], goal: tuple[float, float], radius: float) -> list[Child]:
    """``way`` up to its first state in the goal region (all of it if none is)."""
    for k, child in enumerate(way):
        if at_goal(child.state, goal, radius):
            return way[:k + 1]
    return way


def _record(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
            config: PlannerConfig, evaluator: Evaluator, path: list[int],
            meta: dict[str, Any], nodes: list[Node]) -> Trajectory:
    children = [nodes[path[0]].child]
    controls: list[np.ndarray] = []
    for i in path[1:]:
        node = nodes[i]
        assert node.control is not None
        controls.extend([node.control] * (len(node.via) + 1))
        children.extend([*node.via, node.child])
    controls.append(evaluator.final_control(children[-1]))
    states = [c.state for c in children]
    info = {"planner": "search", "metric": config.metric, "planner_config": config.as_dict(),
            "start": [start.x, start.y, start.heading], "goal": list(goal),
            "steps": len(states) - 1}
    times = np.arange(len(states)) * config.dt
    return record_trajectory(robot, terrain, states, np.array(controls), times, evaluator.grid,
                             config.contact, metadata={**info, **meta},
                             maps=[c.smap for c in children], counts=[c.fac for c in children])
