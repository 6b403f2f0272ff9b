"""OMPL's control planners as peers of the project's: ``ompl-rrt``, ``ompl-kpiece``, ``ompl-est``.

The same problem as :mod:`planners.algorithms.search` handed to OMPL's kinodynamic planners (RRT,
KPIECE1, EST of ``ompl.control``; the ``[ompl]`` extra, ``pip install 'mm_fac[ompl]'``):

- **State space**: ``SE2 (x [m], y [m], heading [rad] on SO2) x R^(2 + 2 n_arm)`` (``v``
  [m/s], ``heading_rate`` [rad/s], then a free arm's angles [rad] and rates [rad/s]); ``(x,
  y)`` bounded by the terrain's extent (an unbounded terrain: the box around start and goal
  widened by :data:`WORKSPACE_MARGIN`), speeds by ``v_min``/``v_max`` (``v_min`` resolved from
  the robot, :func:`planners.algorithms.config.resolve_v_min`: ``-v_max`` for a drive that
  reverses) and ``heading_rate_max``, the arm by its joint limits.
- **Control space**: ``u = (vdot [m/s^2], heading_accel [rad/s^2], arm accelerations
  [rad/s^2])`` bounded by the FAC grid (:func:`mm_fac.stability.map.default_grid`).
- **Propagation**: one OMPL control is one project step: propagation step ``config.dt``, control
  duration exactly 1 step (``setMinMaxControlDuration(1, 1)``), so every edge of OMPL's tree is
  one step of :func:`mm_fac.motion.evolution.integrate`, as in the project's planners.
- **Stable-control projection**: OMPL samples controls uniformly in the grid's box (a Python
  control sampler cannot be plugged into OMPL 2.0.1's bindings) and most are unstable, so the
  propagator projects: a sampled control inside the state's candidate set (the metric's stable
  set ``G u <= h`` intersected with the velocity, drive and joint limits after the step,
  :func:`planners.algorithms.expansion.candidate_rows`) is applied as it is; any other is
  replaced by the nearest (in grid-range-scaled coordinates) of :data:`PROJECTION_CANDIDATES`
  stable controls drawn on the fine grid
  (:meth:`planners.algorithms.expansion.Evaluator.candidates`). The applied control is written
  back into OMPL's control, so the tree and its solution path hold the controls
  actually applied. A state with no stable control within the limits propagates to an invalid
  state.
- **Validity**: within the state space's bounds, on the map, FAC > 0.
- **Goal**: within ``goal_radius`` of the goal, horizontally (a sampleable region: RRT's and
  EST's goal bias draw states in that disc).
- **Termination**: ``time_limit`` [s], ``max_expansions`` (here: a budget of propagations, one
  per tree extension; 0 for none) or Ctrl-C, polled by OMPL through a Python termination
  condition that also reports progress.

The solution path is re-integrated from the start with the applied controls by the same
project step OMPL propagated with, so the recorded trajectory is exactly the evolution model
(``metadata["ompl"]["max_state_deviation"]`` compares it with OMPL's states: 0); every state's
FAC and applied control are then checked again on its own stability map
(``metadata["ompl"]["verified"]``). Headings are recorded continuous (OMPL's SO2 wraps them).

Settings read: ``planner``, ``metric`` (its stable set), ``dt``, ``v_min``, ``v_max``,
``heading_rate_max``, ``arm_brake_accel``, ``goal_radius``, ``grid_points``, ``contact``,
``seed``, ``time_limit``, ``max_expansions``; the search's lattice, cost and ``min_fac``,
``candidates`` (the projection draws :data:`PROJECTION_CANDIDATES`), ``lookahead`` and
``max_steps`` (OMPL's paths have no step bound) are not used.

Ends with a status (:data:`STATUSES`): ``reached``, ``timeout`` (no exact solution within the
limits: OMPL's approximate solution, the path to the state closest to the goal, is the partial
path), ``interrupted`` (Ctrl-C, the same partial path), ``exhausted`` (OMPL reports the problem
infeasible), ``start_unstable`` (the start has FAC 0). Repeatable for a seed when bounded by
``max_expansions`` rather than the wall clock (OMPL's RNG is seeded with ``seed + 1``: OMPL
ignores a seed of 0).
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from mm_fac.errors import InputError, MissingExtraError, OutOfMapError
from mm_fac.fac.constraints import Constraints
from mm_fac.motion import evolution
from mm_fac.motion.state import State
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot
from mm_fac.stability.map import stability_map, stability_map_batch
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain
from planners.algorithms.clock import plan_clock
from planners.algorithms.config import PlannerConfig, limit_rows, resolve_v_min
from planners.algorithms.expansion import Evaluator, at_goal, candidate_rows, checked_problem
from planners.algorithms.metrics import Child

OMPL_PLANNERS: dict[str, str] = {"ompl-rrt": "RRT", "ompl-kpiece": "KPIECE1", "ompl-est": "EST"}
"""``PlannerConfig.planner`` -> the ``ompl.control`` planner class it runs."""

STATUSES = ("reached", "timeout", "interrupted", "exhausted", "start_unstable")
"""How an OMPL peer run ends (see the module docstring)."""

PROJECTION_CANDIDATES = 256
"""Stable controls drawn per state to project an unstable sampled control onto."""

WORKSPACE_MARGIN = 2.0
"""Margin [m] around start and goal of the ``(x, y)`` box on an unbounded terrain."""

RRT_GOAL_BIAS = 0.2
"""Share of RRT's samples drawn in the goal region (OMPL's default 0.05). With control-space
RRT every extension applies a random (projected) control to the nearest node, so the goal
bias is what pulls the tree to the goal: on flat ground, 3 m, 1500 propagations, 0.05 reached
1 of 4 seeds, 0.2 all 4."""

VELOCITY_WEIGHT = 0.25
"""Weight of the speeds-and-arm part of OMPL's state distance (the SE2 part has weight 1)."""

PROGRESS_INTERVAL = 0.25
"""Least wall-clock time [s] between two progress reports."""

Progress = Callable[[int, float, float | None], None]
"""Called as OMPL plans with (propagations, distance of the closest valid state to the goal
[m], its normalised FAC)."""


def import_ompl(feature: str = "the OMPL planners") -> tuple[ModuleType, ModuleType, ModuleType]:
    """``(ompl.base, ompl.control, ompl.util)``; :class:`MissingExtraError` without the extra."""
    try:
        from ompl import base, control, util
    except ImportError:
        raise MissingExtraError("ompl", feature) from None
    return base, control, util


@dataclass
class OmplStats:
    """Counters of one OMPL run (``metadata["ompl"]``).

    Attributes
    ----------
    propagations : int
        Calls of the propagator (one per tree extension attempt).
    unstable_samples : int
        Sampled controls outside the state's stable set (the metric's ``G u <= h``, without
        the velocity and joint limits).
    projected : int
        Sampled controls outside the state's candidate set (stable and within the limits),
        replaced by the nearest candidate.
    no_stable_control : int
        Propagations from a state without any stable control within the limits.
    left_map : int
        Propagations whose step left the map.
    validity_checks : int
        States OMPL asked the validity of.
    invalid : int
        Of those, the ones out of bounds, off the map or with FAC 0.
    """

    propagations: int = 0
    unstable_samples: int = 0
    projected: int = 0
    no_stable_control: int = 0
    left_map: int = 0
    validity_checks: int = 0
    invalid: int = 0

    def as_dict(self) -> dict[str, float]:
        """JSON-ready form, with ``projected_share`` and ``unstable_share`` of the propagations."""
        out: dict[str, float] = dict(vars(self))
        total = max(1, self.propagations)
        out["projected_share"] = self.projected / total
        out["unstable_share"] = self.unstable_samples / total
        return out


def step(terrain: Terrain, robot: Robot, state: State, control: np.ndarray, dt: float) -> State:
    """One project step from ``state`` under ``control``, heading wrapped to [-pi, pi] [rad].

    The propagator OMPL plans with, and the re-integration of its solution (OutOfMapError if
    the step leaves the map).
    """
    after = evolution.integrate(terrain, robot.wheels, state, control[None], dt)[0]
    return after.replace(heading=math.remainder(after.heading, 2.0 * math.pi))


class OmplProblem:
    """The planning problem in OMPL's terms: spaces, propagator, validity, goal and counters.

    Built for one run of :func:`plan`; the OMPL objects live in :attr:`si` and :attr:`pdef`.
    """

    def __init__(self, robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
                 config: PlannerConfig, evaluator: Evaluator):
        ob, oc, _ = import_ompl(f"planner {config.planner!r}")
        self.robot, self.terrain, self.goal, self.config = robot, terrain, goal, config
        self.evaluator = evaluator
        self.n_arm = robot.n_arm
        self.stats = OmplStats()
        self.children: dict[tuple[float, ...], Child] = {}
        self.candidates: dict[tuple[float, ...], np.ndarray] = {}
        self.closest: tuple[float, float | None] = (math.inf, None)
        self.last_result: tuple[float, ...] | None = None
        self.stop_requested = False
        self.error: Exception | None = None
        grid = evaluator.grid
        self.control_scale = np.asarray(grid.upper) - np.asarray(grid.lower)

        se2 = ob.SE2StateSpace()
        se2.setBounds(self._bounds(ob, *self._workspace(start)))
        rates = ob.RealVectorStateSpace(2 + 2 * self.n_arm)
        limit = np.asarray(robot.arm_velocity_limit, dtype=float)
        rates.setBounds(self._bounds(
            ob, [config.v_min, -config.heading_rate_max, *robot.arm_lower, *(-limit)],
            [config.v_max, config.heading_rate_max, *robot.arm_upper, *limit]))
        space = ob.CompoundStateSpace()
        space.addSubspace(se2, 1.0)
        space.addSubspace(rates, VELOCITY_WEIGHT)
        space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(space, 0))  # (x, y)
        controls = oc.RealVectorControlSpace(space, 2 + self.n_arm)
        controls.setBounds(self._bounds(ob, grid.lower, grid.upper))
        si = oc.SpaceInformation(space, controls)
        si.setStatePropagator(self.propagate)
        si.setStateValidityChecker(self.valid)
        si.setPropagationStepSize(config.dt)
        si.setMinMaxControlDuration(1, 1)
        si.setup()
        self.space, self.si = space, si
        self.start = self.to_ompl(start.replace(
            heading=math.remainder(start.heading, 2.0 * math.pi)))
        self.pdef = ob.ProblemDefinition(si)
        self.pdef.addStartState(self.start)
        self.goal_region = _goal_region(ob, si, self)
        self.pdef.setGoal(self.goal_region)

    @staticmethod
    def _bounds(ob: ModuleType, lower: Any, upper: Any) -> Any:
        bounds = ob.RealVectorBounds(len(lower))
        for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        return bounds

    def _workspace(self, start: State) -> tuple[list[float], list[float]]:
        """``(x, y)`` bounds [m]: the terrain's, or the margined box around start and goal."""
        bounds = self.terrain.bounds
        if bounds is not None:
            return [bounds[0], bounds[2]], [bounds[1], bounds[3]]
        xs, ys = (start.x, self.goal[0]), (start.y, self.goal[1])
        return ([min(xs) - WORKSPACE_MARGIN, min(ys) - WORKSPACE_MARGIN],
                [max(xs) + WORKSPACE_MARGIN, max(ys) + WORKSPACE_MARGIN])

    def release(self) -> None:
        """Drop the OMPL objects' references to this problem (they hold its bound methods).

        The cycle OMPL object -> callback -> problem -> OMPL object is invisible to Python's
        garbage collector; without this nanobind reports the objects leaked at exit.
        """
        self.si.setStatePropagator(_no_propagation)
        self.si.setStateValidityChecker(_never_valid)

    # -- conversions -------------------------------------------------------------------------

    def values(self, ompl_state: Any) -> tuple[float, ...]:
        """``(x, y, heading, v, heading_rate, arm angles..., arm rates...)`` of an OMPL state."""
        pose, rates = ompl_state[0], ompl_state[1]
        return (pose.getX(), pose.getY(), pose.getYaw(), *rates[0:2 + 2 * self.n_arm])

    def to_state(self, values: tuple[float, ...]) -> State:
        """The project State of :meth:`values`."""
        n = self.n_arm
        return State(*values[:5], arm_angles=values[5:5 + n], arm_rates=values[5 + n:])

    def write(self, state: State, ompl_state: Any) -> None:
        """Store ``state`` into an allocated OMPL state."""
        pose, rates = ompl_state[0], ompl_state[1]
        pose.setXY(state.x, state.y)
        pose.setYaw(state.heading)
        rates[0:2 + 2 * self.n_arm] = [state.v, state.heading_rate, *state.arm_angles,
                                       *state.arm_rates]

    def to_ompl(self, state: State) -> Any:
        """A new OMPL state holding ``state``."""
        ompl_state = self.space.allocState()
        self.write(state, ompl_state)
        return ompl_state

    # -- what OMPL calls ---------------------------------------------------------------------

    def child(self, values: tuple[float, ...]) -> Child | None:
        """The measured state of ``values`` (remembered), None off the map."""
        known = self.children.get(values)
        if known is not None:
            return known
        state = self.to_state(values)
        try:
            smap = stability_map(self.robot, self.terrain, state, self.config.contact)
        except OutOfMapError:
            return None
        count = self.evaluator.count(smap)
        flat = self.evaluator.flat_fac
        distance = math.hypot(state.x - self.goal[0], state.y - self.goal[1])
        known = Child(state, smap, distance, count, count / flat if flat else 0.0, None)
        self.children[values] = known
        return known

    def valid(self, ompl_state: Any) -> bool:
        """OMPL's state validity: within bounds, on the map, FAC > 0."""
        self.stats.validity_checks += 1
        try:
            values = self.values(ompl_state)
            ok = bool(np.all(np.isfinite(values))) and self.si.satisfiesBounds(ompl_state)
            known = self.child(values) if ok else None
            ok = known is not None and bool(known.fac)
            if (ok and known is not None and values == self.last_result
                    and known.distance < self.closest[0]):
                self.closest = (known.distance, known.normalized_fac)
        except KeyboardInterrupt:
            self.stop_requested, ok = True, False
        except Exception as error:  # noqa: BLE001 - re-raised by plan() after OMPL returns
            self.error, self.stop_requested, ok = error, True, False
        if not ok:
            self.stats.invalid += 1
        return ok

    def applied_control(self, current: Child, sampled: np.ndarray) -> np.ndarray | None:
        """``sampled`` if within the candidate set, else the nearest stable control; None if none.

        The candidate set is :func:`planners.algorithms.expansion.candidate_rows` of ``current``.
        """
        if not self.evaluator.metric.candidate_set(current.smap).feasible(sampled):
            self.stats.unstable_samples += 1
        rows: Constraints = candidate_rows(self.robot, self.evaluator.metric, current,
                                           self.config)
        if rows.feasible(sampled):
            return sampled
        key = _values(current.state)
        options = self.candidates.get(key)
        if options is None:
            options = self.evaluator.candidates(current, seed=self.config.seed,
                                                n=PROJECTION_CANDIDATES)
            self.candidates[key] = options
        if options.shape[0] == 0:
            return None
        self.stats.projected += 1
        nearest = np.argmin(np.linalg.norm((options - sampled) / self.control_scale, axis=1))
        return options[int(nearest)]

    def propagate(self, start: Any, control: Any, duration: float, result: Any) -> None:
        """OMPL's state propagator: project the control, one project step, write the result.

        The applied control is written into ``control``; a start without a stable control, or
        a step off the map, gives a NaN result (invalid).
        """
        self.stats.propagations += 1
        try:
            values = self.values(start)
            current = self.child(values)
            n_u = 2 + self.n_arm
            sampled = np.array([control[i] for i in range(n_u)])
            applied = None if current is None else self.applied_control(current, sampled)
            if applied is None or current is None:
                self.stats.no_stable_control += 1
                after = None
            else:
                for i in range(n_u):
                    control[i] = float(applied[i])
                try:
                    after = step(self.terrain, self.robot, current.state, applied, duration)
                except OutOfMapError:
                    self.stats.left_map += 1
                    after = None
            if after is None:
                result[0].setXY(math.nan, math.nan)
            else:
                self.write(after, result)
                self.last_result = self.values(result)
        except KeyboardInterrupt:
            self.stop_requested = True
            result[0].setXY(math.nan, math.nan)
        except Exception as error:  # noqa: BLE001 - re-raised by plan() after OMPL returns
            self.error, self.stop_requested = error, True
            result[0].setXY(math.nan, math.nan)


def _no_propagation(start: Any, control: Any, duration: float, result: Any) -> None:
    """A propagator that holds no reference (see :meth:`OmplProblem.release`)."""


def _never_valid(state: Any) -> bool:
    """A validity checker that holds no reference (see :meth:`OmplProblem.release`)."""
    return False


def _goal_region(ob: ModuleType, si: Any, problem: OmplProblem) -> Any:
    """The goal disc as an OMPL sampleable goal region (seeded draws for the goal bias)."""
    config, goal = problem.config, problem.goal
    rng = np.random.default_rng(config.seed)
    state_bounds = problem.space.getSubspace(1).getBounds()
    n_rates = 2 + 2 * problem.n_arm

    class GoalDisc(ob.GoalSampleableRegion):  # type: ignore[misc, name-defined]
        def __init__(self) -> None:
            super().__init__(si)
            self.setThreshold(config.goal_radius)

        def distanceGoal(self, state: Any) -> float:  # noqa: N802 - OMPL's name
            pose = state[0]
            return math.hypot(pose.getX() - goal[0], pose.getY() - goal[1])

        def sampleGoal(self, state: Any) -> None:  # noqa: N802 - OMPL's name
            radius = config.goal_radius * math.sqrt(rng.uniform())
            angle = rng.uniform(-math.pi, math.pi)
            state[0].setXY(goal[0] + radius * math.cos(angle), goal[1] + radius * math.sin(angle))
            state[0].setYaw(rng.uniform(-math.pi, math.pi))
            state[1][0:n_rates] = [rng.uniform(state_bounds.low[i], state_bounds.high[i])
                                   for i in range(n_rates)]

        def maxSampleCount(self) -> int:  # noqa: N802 - OMPL's name
            return 2**31 - 1

    return GoalDisc()


@contextmanager
def _sigint_requests_stop(problem: OmplProblem) -> Iterator[None]:
    """Ctrl-C during planning asks OMPL to stop (in the main thread; elsewhere, nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        problem.stop_requested = True

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def _quiet_ompl(ou: ModuleType) -> Iterator[None]:
    """OMPL's log at warnings and above while planning."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    try:
        yield
    finally:
        ou.setLogLevel(level)


def _seed_ompl(ou: ModuleType, seed: int) -> None:
    """Seed OMPL's RNGs with ``seed + 1`` (OMPL ignores 0; its reseeding error is silenced)."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) + 1)
    finally:
        ou.setLogLevel(level)


@dataclass
class Solution:
    """What OMPL returned, in project terms.

    Attributes
    ----------
    status, stopped_by, message : str
        The run's status (:data:`STATUSES`), why planning stopped, and the explanation.
    controls : list of np.ndarray
        The applied controls of the solution path (exact or approximate), one per step.
    ompl_states : list of tuple
        The path's OMPL states as :meth:`OmplProblem.values` (heading wrapped).
    info : dict
        ``metadata["ompl"]``: OMPL's planner and status, the counters, the path's duration.
    """

    status: str
    stopped_by: str
    message: str
    controls: list[np.ndarray]
    ompl_states: list[tuple[float, ...]]
    info: dict[str, Any]


def plan(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
         config: PlannerConfig | None = None, progress: Progress | None = None,
         metadata: dict[str, Any] | None = None) -> Trajectory:
    """Plan from ``start`` to the goal region around ``goal`` = (x, y) [m] with OMPL.

    ``config.planner`` is ``ompl-rrt``, ``ompl-kpiece`` or ``ompl-est`` (default
    ``ompl-rrt``). Returns the :class:`Trajectory` (status in ``metadata["status"]``, see
    :data:`STATUSES`; OMPL's counters in ``metadata["ompl"]``). Bounded by
    ``config.time_limit`` [s] and ``config.max_expansions`` (propagations); Ctrl-C returns
    the partial path.

    Raises
    ------
    MissingExtraError
        If OMPL's Python bindings (the ``[ompl]`` extra) are not installed.
    """
    began = plan_clock()  # the budget holds from here: imports, set-up, the solve
    config = resolve_v_min(robot, config or PlannerConfig(planner="ompl-rrt"))
    if config.planner not in OMPL_PLANNERS:
        raise InputError(f"planners.algorithms.ompl_peer runs {sorted(OMPL_PLANNERS)}, got "
                         f"{config.planner!r}")
    if config.terrain_sigma:
        raise InputError(f"terrain_sigma = {config.terrain_sigma:g}: the OMPL planners judge "
                         "states on the map alone; use planner 'search' or 'greedy'")
    import_ompl(f"planner {config.planner!r}")
    goal = checked_problem(robot, terrain, start, goal)
    evaluator = Evaluator(robot, terrain, goal, config, always_count=True)
    root = evaluator.child(start)
    if not root.fac:
        solution = Solution("start_unstable", "start_unstable",
                            f"the start has FAC {root.fac} (required > 0)", [], [],
                            {"planner": OMPL_PLANNERS[config.planner]})
    elif at_goal(start, goal, config.goal_radius):
        solution = Solution("reached", "start_at_goal", "the start is in the goal region", [],
                            [], {"planner": OMPL_PLANNERS[config.planner]})
    else:
        solution = _solve(robot, terrain, start, goal, config, evaluator, progress, began)
    planning_seconds = time.perf_counter() - began
    chain = reintegrate(terrain, robot, start, solution.controls, config.dt)
    if solution.ompl_states:
        solution.info["max_state_deviation"] = float(np.max(np.abs(
            np.array([_values(s) for s in chain]) - np.array(solution.ompl_states))))
    states = continuous_headings(start, chain)
    maps = stability_map_batch(robot, terrain, states, config.contact)
    counts = [evaluator.count(m) for m in maps]
    unstable = [k for k, (smap, u) in enumerate(zip(maps, solution.controls, strict=False))
                if not counts[k] or not (evaluator.metric.candidate_set(smap)
                                         & limit_rows(robot, states[k], config)).feasible(u)]
    if len(states) > 1 and not counts[-1]:
        unstable.append(len(states) - 1)
    solution.info.update(verified=not unstable, unstable_steps=unstable)
    message = solution.message
    if unstable:
        message += f"; NOT VERIFIED: steps {unstable} have FAC 0 or an unstable control"
    last = Child(states[-1], maps[-1], 0.0, counts[-1], None, None)
    recorded = np.array([*solution.controls, evaluator.final_control(last)])
    info = {"status": solution.status, "message": message, "stopped_by": solution.stopped_by,
            "planner": config.planner, "metric": config.metric,
            "planner_config": config.as_dict(), "start": [start.x, start.y, start.heading],
            "goal": list(goal), "steps": len(states) - 1, "planning_seconds": planning_seconds,
            "ompl": solution.info, **(metadata or {})}
    times = np.arange(len(states)) * config.dt
    return record_trajectory(robot, terrain, states, recorded, times, evaluator.grid,
                             config.contact, metadata=info, maps=maps, counts=counts)


def _values(state: State) -> tuple[float, ...]:
    return (state.x, state.y, state.heading, state.v, state.heading_rate, *state.arm_angles,
            *state.arm_rates)


def reintegrate(terrain: Terrain, robot: Robot, start: State, controls: list[np.ndarray],
                dt: float) -> list[State]:
    """The states of ``controls`` applied from ``start`` by :func:`step` (headings wrapped).

    The same computation OMPL's propagator made, so the same states as OMPL's path.
    """
    states = [start.replace(heading=math.remainder(start.heading, 2.0 * math.pi))]
    for u in controls:
        states.append(step(terrain, robot, states[-1], u, dt))
    return states


def continuous_headings(start: State, states: list[State]) -> list[State]:
    """``states`` (headings wrapped) with headings made continuous from ``start.heading``."""
    out = [start]
    for before, after in zip(states, states[1:], strict=False):
        turn = math.remainder(after.heading - before.heading, 2.0 * math.pi)
        out.append(after.replace(heading=out[-1].heading + turn))
    return out


def _run(ob: ModuleType, oc: ModuleType, problem: OmplProblem, name: str,
         progress: Progress | None, deadline: float) -> tuple[Any, str]:
    """Run OMPL's planner ``name`` on ``problem``: (its PlannerStatus, why it stopped).

    The termination condition OMPL polls every iteration reports progress and stops at the
    deadline (``time.perf_counter()`` [s]), the propagation budget or a requested stop.
    """
    config = problem.config
    planner = getattr(oc, name)(problem.si)
    if name == "RRT":
        planner.setGoalBias(RRT_GOAL_BIAS)
    planner.setProblemDefinition(problem.pdef)
    planner.setup()
    last_report = time.perf_counter()
    stopped_by = ""

    def terminate() -> bool:
        nonlocal last_report, stopped_by
        now = time.perf_counter()
        try:
            if progress is not None and now - last_report >= PROGRESS_INTERVAL:
                last_report = now
                progress(problem.stats.propagations, *problem.closest)
        except KeyboardInterrupt:
            problem.stop_requested = True
        except Exception as error:  # noqa: BLE001 - re-raised after OMPL returns
            problem.error, problem.stop_requested = error, True
        if problem.stop_requested:
            stopped_by = "interrupted" if problem.error is None else "error"
        elif config.max_expansions and problem.stats.propagations >= config.max_expansions:
            stopped_by = "max_expansions"
        elif now >= deadline:
            stopped_by = "time_limit"
        return bool(stopped_by)

    with _sigint_requests_stop(problem):
        result = planner.solve(ob.PlannerTerminationCondition(terminate))
    return result, stopped_by


def _solve(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
           config: PlannerConfig, evaluator: Evaluator, progress: Progress | None,
           began: float) -> Solution:
    """Build the OMPL problem and planner, run it, return its path."""
    ob, oc, ou = import_ompl(f"planner {config.planner!r}")
    name = OMPL_PLANNERS[config.planner]
    with _quiet_ompl(ou):
        _seed_ompl(ou, config.seed)  # before any OMPL object draws its RNG's seed
        problem = OmplProblem(robot, terrain, start, goal, config, evaluator)
        try:
            result, stopped_by = _run(ob, oc, problem, name, progress,
                                      deadline=began + config.time_limit)
        finally:
            problem.release()
    if problem.error is not None:
        raise problem.error
    kind = result.getStatus()
    types = ob.PlannerStatus.PlannerStatusType
    info: dict[str, Any] = {"planner": name, "status": result.asString(),
                            **problem.stats.as_dict()}
    controls: list[np.ndarray] = []
    ompl_states = [problem.values(problem.start)]
    if problem.pdef.hasSolution():
        path = problem.pdef.getSolutionPath()
        n_u = 2 + robot.n_arm
        controls = [np.array([c[i] for i in range(n_u)]) for c in path.getControls()]
        ompl_states = [problem.values(s) for s in path.getStates()]
        info["path_duration"] = path.length()  # [s]: OMPL's length of a control path
        durations = path.getControlDurations()
        if not np.allclose(durations, config.dt):
            raise RuntimeError(f"OMPL returned control durations {sorted(set(durations))} s, "
                               f"expected one step of {config.dt} s each")
    closest = math.hypot(ompl_states[-1][0] - goal[0], ompl_states[-1][1] - goal[1])
    counters = (f"{problem.stats.propagations} propagations, "
                f"{100 * info['projected_share']:.0f}% of the sampled controls projected")
    if kind == types.EXACT_SOLUTION:
        return Solution("reached", stopped_by or "exact_solution",
                        f"goal reached by OMPL's {name} in {len(controls)} steps "
                        f"({counters})", controls, ompl_states, info)
    if kind == types.INFEASIBLE:
        return Solution("exhausted", stopped_by or "infeasible",
                        f"OMPL's {name} reports the problem infeasible ({counters})",
                        controls, ompl_states, info)
    status = "interrupted" if stopped_by == "interrupted" else "timeout"
    return Solution(status, stopped_by or "ompl",
                    f"no path within {stopped_by.replace('_', ' ') or 'OMPL'} ({counters}); "
                    f"the partial path ends {closest:.2f} m from the goal", controls,
                    ompl_states, info)
