r"""Trajectory optimisation by direct collocation (CasADi + IPOPT) under the cwc condition.

**Transcription.** ``N`` intervals of equal length ``dt = T / N``, the duration ``T`` [s] a
decision variable. The control ``u_k`` is held constant on interval ``k`` (a zero-order hold,
as the planner and the re-timing apply controls). Decision variables:

- the state ``X_k = (x, y, heading, v, heading_rate, arm angles, arm rates)`` at every knot
  ``k = 0..N`` and the posture ``q_k = (z, roll, pitch)`` there;
- ``u_k`` and the posture ``q_k^m`` at each interval's midpoint;
- the wheel forces ``C = [T_1..T_n, N_1..N_n, L_1..L_n]`` [N] of the ``n`` contacts at three
  force points per interval: its start (``X_k``), its midpoint and its end (``X_{k+1}``), each
  under ``u_k``, so that every knot holds with the control leaving it and the one arriving at
  it; an entry a contact does not carry (a caster's ``T`` and ``L``, an omni wheel's ``L``) is
  fixed at 0;
- with the ``stability`` and ``mixed`` objectives, the smallest normalised slack ``s``.

Constraints:

- **evolution model** (:mod:`mm_fac.motion.evolution`, eq. 16, 34): ``v``, ``heading_rate`` and the
  arm rates rise linearly and ``heading`` and the arm angles quadratically under ``u_k``
  (exact, as the evolution model integrates them); ``(x, y)`` follow the unicycle
  ``f = v cos(pitch) (cos heading, sin heading)`` by Hermite-Simpson collocation:
  ``xy_m = (xy_k + xy_{k+1}) / 2 + dt (f_k - f_{k+1}) / 8`` and
  ``xy_{k+1} = xy_k + dt (f_k + 4 f_m + f_{k+1}) / 6`` (fourth order, like the planner's RK4);
- **posture** (eq. 3): ``F(q, p) = 0`` at every knot and midpoint
  (:func:`mm_fac.optimize.symbolic.posture_residual`);
- **contact** (eq. 28): ``A(X, q) C = D(X, q, u)`` at every force point, with the friction
  rows of :func:`~mm_fac.physics.contact.constraint_rows` (the pyramids
  ``+-T_i +-L_i <= rho N_i``, 16 rows for four wheels, ``rho`` times the friction scale) and
  ``N_i >= N_min``: the contact-wrench-cone condition written with the forces;
- start state fixed (position, heading, arm angles; speeds by the ``start`` option), the
  final ``(x, y)`` within the goal region (the planner's goal and ``goal_radius``, else the
  planned end point with the default radius), end speeds by the ``end`` option;
- ``v >= v_min``: the planner's recorded ``v_min`` when it is >= 0 (0: forward only, as the
  planner drove); a planner that reversed (``v_min < 0``) leaves ``v`` as free backwards as
  forwards (its ``v_min = -v_max`` is a planning setting, like ``v_max``, which the optimiser
  does not keep either); the arm's position and rate limits (URDF), and the optional speed,
  rate and acceleration limits of :class:`~mm_fac.timescaling.Limits`;
- ``T <= T_ref``, the re-timed duration of the same path under the same condition (so the
  optimum may only improve on it; with the ``stability`` objective ``T`` may take up to the
  planned duration instead), ``T >= T_ref / 100``.

**Objectives** (plus ``smoothing / N * sum_k |(u_{k+1} - u_k) / 10|^2``, which keeps the
singular arcs of a minimum-time problem well posed; 0 turns it off):

- ``time``: ``T / T_ref``;
- ``stability``: ``-s``, ``s >= 0`` the smallest normalised slack of the pyramid rows at all
  force points: ``(rho N_i -+ T_i -+ L_i) / (m g) >= s`` and ``(N_i - N_min) / (m g) >= s``;
- ``mixed``: ``T / T_ref - stability_weight * s``.

**Check and back-off**: every optimum is resampled and judged independently
(:mod:`mm_fac.optimize.verification`). The rows hold at the force points only; where a state
between them fails, the pyramid and floor rows are tightened by a back-off (:data:`BACKOFF_ROUNDS`)
and the problem solved again from the last optimum. Only an optimum that passes is ``solved``.

**Warm start**: the re-timed trajectory (for ``stability`` and ``mixed``, the time optimum
from it first) (:func:`mm_fac.timescaling.retime` of the path with
the ``cwc`` model, the same friction scale, normal floor, limits and end speeds), resampled
at the knots; forces from the project's cwc distribution
(:func:`mm_fac.physics.contact.cone_distribution`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mm_fac.conventions import GRAVITY
from mm_fac.errors import InputError, TimeScalingError
from mm_fac.motion import posture as posture_mod
from mm_fac.motion.state import State
from mm_fac.optimize.assembly import Piece, derivatives
from mm_fac.optimize.symbolic import SymbolicModel, symbolic_model
from mm_fac.optimize.verification import Verification, verify
from mm_fac.physics.contact import (
    ContactModel,
    cone_distribution,
    constraint_rows,
    normal_rows,
)
from mm_fac.physics.layout import carried_columns, carry_key
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot
from mm_fac.stability.map import stability_map_batch
from mm_fac.timescaling import Limits, retime
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain

OBJECTIVES = ("time", "stability", "mixed")
BOUNDARY = ("auto", "original", "rest", "free")
DEFAULT_GOAL_RADIUS = 0.25
"""Goal radius [m] when the trajectory's metadata records none (PlannerConfig's default)."""
INTERVAL_SECONDS = 0.25
"""``n_intervals="auto"``: about one interval per this many seconds of the re-timed duration."""
AUTO_INTERVALS = (20, 60)
"""``n_intervals="auto"``: at least and at most this many intervals."""
BACKOFF_ROUNDS = 4
"""Solves at most: after an optimum fails the independent check between its force points,
the pyramid and floor rows are tightened (by twice the worst facet deficit, at least doubled,
at least 1e-3 m g) and solved again from it."""
_CONTROL_SCALE = 10.0  # [m/s^2], [rad/s^2]: the smoothing term's unit


@dataclass(frozen=True)
class OptimizeResult:
    """An optimised trajectory and what it took.

    Attributes
    ----------
    status : str
        ``"solved"`` (IPOPT converged and every resampled state passed the independent check),
        ``"unverified"`` (IPOPT converged, the check failed) or ``"failed"`` (IPOPT did not
        converge; :attr:`solver_status` says how).
    solver_status : str
        IPOPT's return status.
    verified : bool
        Whether the independent check passed (:mod:`mm_fac.optimize.verification`).
    trajectory : Trajectory
        The optimised trajectory at the knots (cwc model; row ``k``'s control held to ``k+1``).
    duration_before, duration_retimed, duration_after : float
        Planned, re-timed (the warm start and upper bound; ``nan`` if re-timing failed) and
        optimised durations [s].
    objective : str
        ``time``, ``stability`` or ``mixed``.
    min_slack : float
        Smallest normalised slack ``s`` of the pyramid and floor rows at the force points
        (the optimiser's own forces; dimensionless, share of ``m g``).
    min_margin : float
        Worst facet margin of the independent check [N] (:class:`Verification`).
    verification : Verification
        The check's findings.
    solve_seconds : float
        IPOPT's wall time [s].
    build_seconds : float
        Setting up the NLP (re-timing, warm start, CasADi graph) [s].
    iterations : int
        IPOPT iterations.
    n_variables, n_constraints, n_intervals : int
        Sizes of the NLP.
    retimed : Trajectory or None
        The re-timed trajectory (the warm start), ``None`` if re-timing failed.
    notes : tuple of str
        What was adjusted (goal region source, a failed re-timing, ...).
    """

    status: str
    solver_status: str
    verified: bool
    trajectory: Trajectory
    duration_before: float
    duration_retimed: float
    duration_after: float
    objective: str
    min_slack: float
    min_margin: float
    verification: Verification
    solve_seconds: float
    build_seconds: float
    iterations: int
    n_variables: int
    n_constraints: int
    n_intervals: int
    retimed: Trajectory | None = None
    notes: tuple[str, ...] = ()

    def summary(self) -> dict[str, Any]:
        """JSON-ready numbers (the ``mm-fac optimize --json`` keys)."""
        return {"status": self.status, "solver_status": self.solver_status,
                "verified": self.verified, "objective": self.objective,
                "duration_before": self.duration_before,
                "duration_retimed": _json_float(self.duration_retimed),
                "duration_after": self.duration_after, "solve_seconds": self.solve_seconds,
                "build_seconds": self.build_seconds, "iterations": self.iterations,
                "n_variables": self.n_variables, "n_constraints": self.n_constraints,
                "n_intervals": self.n_intervals, "min_margin": self.min_margin,
                "min_slack": self.min_slack,
                "min_normal": self.verification.min_normal,
                "max_defect": self.verification.max_defect,
                "samples_checked": self.verification.n_samples,
                "samples_failed": self.verification.n_failed,
                "path_length": self.trajectory.path_length, "notes": list(self.notes)}


def _json_float(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


def weight_bound(robot: Robot) -> float:
    """Largest ``N_min`` [N] the weight allows: ``m g / n`` for ``n`` contacts.

    The ``n`` normal forces carry the weight: at rest on flat ground ``sum_i N_i = m g``; on a
    slope less (``m g cos(slope)``, friction carries the rest), and an arm can raise the sum
    only while it accelerates upward, which it cannot do for a whole trajectory that starts
    and ends at rest (the time average of the vertical force is ``m g`` then).
    """
    return robot.total_mass * float(-GRAVITY[2]) / robot.wheels.n


def check_min_normal(robot: Robot, min_normal: float) -> None:
    """Refuse a normal-force floor above :func:`weight_bound`, naming the constraint."""
    bound = weight_bound(robot)
    n = robot.wheels.n
    if min_normal > bound:
        raise InputError(
            f"min_normal = {min_normal:g} N is infeasible: the constraint N_i >= N_min on all "
            f"{n} wheels needs sum N_i >= {n * min_normal:g} N, but the normal forces carry "
            f"the robot's weight m g = {n * bound:.4g} N (m = {robot.total_mass:g} kg), so "
            f"N_min <= m g / {n} = {bound:.4g} N")


def _boundary_option(which: str, option: str | float) -> str | float:
    if isinstance(option, bool) or not (option in BOUNDARY or isinstance(option, int | float)):
        raise InputError(f"{which} must be one of {BOUNDARY} or a speed v >= 0 [m/s], got "
                         f"{option!r}")
    if isinstance(option, int | float) and not (math.isfinite(option) and option >= 0):
        raise InputError(f"{which} speed must be finite and >= 0 m/s, got {option!r}")
    return option


def _speeds(trajectory: Trajectory, k: int) -> np.ndarray:
    """``(v, heading_rate, arm rates)`` of state ``k``."""
    return np.concatenate([[trajectory.v[k], trajectory.heading_rate[k]],
                           trajectory.arm_rates[k]])


def _end_speeds(option: str | float, planned: Trajectory, reference: Trajectory, k: int,
                n_arm: int) -> np.ndarray | None:
    """Fixed end speeds ``(v, heading_rate, arm rates)``, or ``None`` when free."""
    if option == "free":
        return None
    if option == "rest":
        return np.zeros(2 + n_arm)
    if option == "original":
        return _speeds(planned, k)
    if option == "auto":
        return _speeds(reference, k)
    return np.concatenate([[float(option)], np.zeros(1 + n_arm)])


def _goal_region(trajectory: Trajectory, notes: list[str]) -> tuple[np.ndarray, float]:
    """Goal centre (x, y) [m] and radius [m]: the planner's if recorded and reached."""
    meta = trajectory.metadata
    radius = float((meta.get("planner_config") or {}).get("goal_radius", DEFAULT_GOAL_RADIUS))
    end = np.array([trajectory.x[-1], trajectory.y[-1]])
    goal = meta.get("goal")
    if goal is not None and np.hypot(*(end - np.asarray(goal, float))) <= radius + 1e-9:
        return np.asarray(goal, dtype=float), radius
    notes.append(f"goal region: the planned end point within {radius:g} m (no reached goal "
                 "recorded)")
    return end, radius


def _reference(trajectory: Trajectory, robot: Robot, terrain: Terrain, cwc: ContactModel,
               limits: Limits, start: str | float, end: str | float, n_grid: int | str,
               notes: list[str]) -> tuple[Trajectory, float]:
    """The re-timed trajectory of the path under the cwc condition, and its duration.

    Falls back to the planned trajectory (duration ``nan``) if re-timing fails.
    """
    relabelled = Trajectory(**trajectory.arrays(),
                            metadata={**trajectory.metadata, "contact": cwc.as_dict()})
    # a speed here is v [m/s]; for the re-timing it is the path speed sd (arclength: v = sd)
    try:
        result = retime(relabelled, robot, terrain, limits=limits, start=start, end=end,
                        n_grid=n_grid)
    except TimeScalingError as error:
        notes.append(f"re-timing failed ({error.reason}); warm start from the planned timing")
        return trajectory, float("nan")
    notes.extend(f"re-timing: {note}" for note in result.notes)
    return result.trajectory, result.solution.duration


def _auto_intervals(duration: float) -> int:
    low, high = AUTO_INTERVALS
    return int(np.clip(math.ceil(duration / INTERVAL_SECONDS), low, high))


@dataclass
class _Layout:
    """Where each block of the decision vector sits (index arrays into ``w``)."""

    duration: int
    states: np.ndarray  # (N + 1, n_x)
    postures: np.ndarray  # (N + 1, 3)
    controls: np.ndarray  # (N, n_u)
    mid_postures: np.ndarray  # (N, 3)
    forces: np.ndarray  # (N, 3, n_C), scaled by the weight
    slack: int | None
    size: int


def _layout(n: int, n_x: int, n_u: int, n_forces: int, with_slack: bool) -> _Layout:
    counter = iter(range(10**9))

    def take(*shape: int) -> np.ndarray:
        return np.array([next(counter) for _ in range(int(np.prod(shape)))]).reshape(shape)

    duration = next(counter)
    states, postures = take(n + 1, n_x), take(n + 1, 3)
    controls, mids, forces = take(n, n_u), take(n, 3), take(n, 3, n_forces)
    slack = next(counter) if with_slack else None
    return _Layout(duration, states, postures, controls, mids, forces, slack, next(counter))


def _unicycle(state: Any, pitch: Any) -> Any:
    return ca.vertcat(state[3] * ca.cos(pitch) * ca.cos(state[2]),
                      state[3] * ca.cos(pitch) * ca.sin(state[2]))


def _hold(state: Any, u: Any, tau: Any, n_arm: int) -> Any:
    """The exact channels of the evolution model after ``tau`` under constant ``u``."""
    heading = state[2] + state[4] * tau + 0.5 * u[1] * tau**2
    v = state[3] + u[0] * tau
    rate = state[4] + u[1] * tau
    arm_rates = state[5 + n_arm:5 + 2 * n_arm]
    angles = state[5:5 + n_arm] + arm_rates * tau + 0.5 * u[2:2 + n_arm] * tau**2
    return heading, v, rate, angles, arm_rates + u[2:2 + n_arm] * tau


def _state_vector(state: State) -> np.ndarray:
    return np.concatenate([[state.x, state.y, state.heading, state.v, state.heading_rate],
                           state.arm_angles, state.arm_rates])


def _interpolate(reference: Trajectory, times: np.ndarray) -> np.ndarray:
    """Reference states (rows ``X``) at ``times`` [s from its start]; linear, heading unwrapped."""
    t = reference.time - reference.time[0]
    columns = [reference.x, reference.y, np.unwrap(reference.heading), reference.v,
               reference.heading_rate, *reference.arm_angles.T, *reference.arm_rates.T]
    return np.column_stack([np.interp(times, t, c) for c in columns])


def _warm_forces(robot: Robot, terrain: Terrain, states: list[State], controls: np.ndarray,
                 rho: float) -> np.ndarray:
    """Force guesses (k, n_C) [N]: the cwc distribution, else the least-squares one.

    The least-squares one of the carried columns: the entries not carried are 0.
    """
    carries = robot.wheels.carries
    carried = carried_columns(carry_key(robot.wheels.n, carries), lateral=True)
    guesses = []
    for smap, u in zip(stability_map_batch(robot, terrain, states, ContactModel("lateral")),
                       controls, strict=True):
        matrix, wrench = smap.forces.matrix, smap.wrench(u)
        inside = cone_distribution(matrix, wrench, rho, carries=carries)
        if inside is None:
            inside = np.zeros(carried.shape[0])
            inside[carried] = np.linalg.lstsq(matrix[:, carried], wrench, rcond=None)[0]
        guesses.append(inside)
    return np.array(guesses)


def _state_of(row: np.ndarray, n_arm: int) -> State:
    return State(row[0], row[1], row[2], row[3], row[4], arm_angles=row[5:5 + n_arm],
                 arm_rates=row[5 + n_arm:5 + 2 * n_arm])


def optimize_trajectory(
    trajectory: Trajectory, robot: Robot | None = None, terrain: Terrain | None = None, *,
    objective: str = "time", start: str | float = "auto", end: str | float = "auto",
    limits: Limits | None = None, n_intervals: int | str = "auto",
    stability_weight: float = 1.0, smoothing: float = 1e-3, max_iter: int = 1000,
    verify_factor: int = 10, verify_tolerance: float = 1e-6, retime_grid: int | str = "auto",
    source: str | None = None,
) -> OptimizeResult:
    """Optimise path, arm motion and timing of ``trajectory`` together (module docstring).

    Parameters
    ----------
    trajectory : Trajectory
        The planned trajectory (its metadata gives robot, terrain, friction and goal).
    robot, terrain : optional
        Override what the metadata says. Terrain: plane or sinusoid.
    objective : str
        ``"time"``, ``"stability"`` or ``"mixed"``.
    start, end : str or float
        Boundary speeds ``(v, heading_rate, arm rates)``: ``"auto"`` (the re-timed
        trajectory's there: the planned speed if the re-timing found it feasible, else the
        nearest feasible one), ``"original"`` (the planned one), ``"rest"``, ``"free"``, or a
        base speed ``v`` [m/s] with zero heading and arm rates (the re-timing reads it as
        the path speed, equal to ``v`` on a straight arclength path).
    limits : Limits, optional
        ``min_normal`` is ``N_min`` [N]; ``friction_scale`` scales ``rho``; speed, rate and
        acceleration limits as in the re-timing.
    n_intervals : int or "auto"
        Collocation intervals ``N`` (>= 2); ``"auto"``: :data:`INTERVAL_SECONDS` of the
        re-timed duration each, within :data:`AUTO_INTERVALS`.
    stability_weight : float
        Weight of ``s`` in the ``mixed`` objective.
    smoothing : float
        Weight of the control-smoothing term (>= 0).
    max_iter : int
        IPOPT's iteration limit.
    verify_factor : int
        Samples per interval of the independent check (:func:`verify`).
    verify_tolerance : float
        Facet margin below zero the check accepts [N].
    retime_grid : int or "auto"
        Grid points of the re-timing (:func:`mm_fac.timescaling.retime`'s ``n_grid``).
    source : str, optional
        Recorded as ``metadata["optimized_from"]["file"]``.

    Raises
    ------
    InputError
        Bad options, an infeasible ``N_min`` (:func:`check_min_normal`), an unsupported
        terrain or joint.
    """
    began = time.perf_counter()
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    start, end = _boundary_option("start", start), _boundary_option("end", end)
    if not (n_intervals == "auto" or (isinstance(n_intervals, int)
                                      and not isinstance(n_intervals, bool) and n_intervals >= 2)):
        raise InputError(f"n_intervals must be an integer >= 2 or 'auto', got {n_intervals!r}")
    for name, value in (("stability_weight", stability_weight), ("smoothing", smoothing)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{name} must be finite and >= 0, got {value!r}")
    if not (isinstance(verify_factor, int) and verify_factor >= 1):
        raise InputError(f"verify_factor must be an integer >= 1, got {verify_factor!r}")
    limits = Limits() if limits is None else limits
    info = trajectory.info
    robot, terrain = info.rebuild(robot, terrain)
    if trajectory.n_states < 2:
        raise InputError("the trajectory needs at least two states")
    check_min_normal(robot, limits.min_normal)
    model = symbolic_model(robot, terrain)  # refuses unsupported terrains and joints first
    rho = limits.friction_scale * info.contact.rho
    cwc = ContactModel("cwc", rho=info.contact.rho, rcond=info.contact.rcond)
    notes: list[str] = []
    reference, duration_retimed = _reference(trajectory, robot, terrain, cwc, limits, start,
                                             end, retime_grid, notes)
    t_ref = duration_retimed if math.isfinite(duration_retimed) else trajectory.duration
    n = _auto_intervals(t_ref) if n_intervals == "auto" else int(n_intervals)
    goal, radius = _goal_region(trajectory, notes)
    start_speeds = _end_speeds(start, trajectory, reference, 0, robot.n_arm)
    end_speeds = _end_speeds(end, trajectory, reference, -1, robot.n_arm)
    v_min = float((trajectory.metadata.get("planner_config") or {}).get("v_min") or 0.0)
    v_min = -math.inf if v_min < 0 else v_min  # reversing allowed: as free as forward
    problem = _Problem(model, robot, terrain, n, rho, limits, objective, stability_weight,
                       smoothing, t_ref, v_min, trajectory.duration)
    nlp, bounds, derivative_options = problem.build(
        _state_vector(trajectory.state(0)), start_speeds, end_speeds, goal, radius)
    guess = problem.warm_start(reference, t_ref)
    options = {"ipopt.max_iter": int(max_iter), "ipopt.print_level": 0, "print_time": False,
               "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6, "ipopt.sb": "yes",
               **derivative_options}
    solver = ca.nlpsol("trajectory", "ipopt", nlp, options)
    build_seconds = time.perf_counter() - began
    solve_seconds, iterations, backoff, x0 = 0.0, 0, 0.0, guess
    rounds: list[dict[str, Any]] = []
    if objective != "time":
        # from the re-timing straight to a slack objective IPOPT can stall (pair 1 of the
        # survey, mixed: no convergence in 200 iterations); the time optimum first is a
        # feasible start for it (same constraints, s >= 0 free)
        first = ca.nlpsol("trajectory_time", "ipopt", problem.time_nlp, options)
        solve_began = time.perf_counter()
        solution = first(x0=x0, **problem.with_backoff(bounds, 0.0))
        solve_seconds += time.perf_counter() - solve_began
        phase = first.stats()
        iterations += int(phase.get("iter_count", 0))
        rounds.append({"phase": "time", "ipopt": str(phase.get("return_status")),
                       "iterations": int(phase.get("iter_count", 0))})
        if phase.get("success", False):
            x0 = np.asarray(solution["x"], dtype=float).ravel()
    for _ in range(BACKOFF_ROUNDS):
        solve_began = time.perf_counter()
        solution = solver(x0=x0, **problem.with_backoff(bounds, backoff))
        solve_seconds += time.perf_counter() - solve_began
        stats = solver.stats()
        iterations += int(stats.get("iter_count", 0))
        w = np.asarray(solution["x"], dtype=float).ravel()
        knots, controls, duration = problem.unpack(w)
        dt = duration / n
        checked = verify(robot, terrain, knots, controls, dt, rho, limits.min_normal,
                         verify_factor, verify_tolerance)
        rounds.append({"backoff_N": backoff * problem.weight, "duration": duration,
                       "ipopt": str(stats.get("return_status")),
                       "iterations": int(stats.get("iter_count", 0)),
                       "min_margin": checked.min_margin, "passed": checked.passed})
        if checked.passed or not stats.get("success", False):
            break
        # twice the worst facet deficit; a failed floor check (facets fine) has no deficit to
        # measure: double the back-off then, from a thousandth of the weight
        backoff = max(backoff + 2.0 * max(-checked.min_margin, 0.0) / problem.weight,
                      2.0 * backoff, 1e-3)
        x0 = w
    backed = [r for r in rounds if "backoff_N" in r]
    if len(backed) > 1:
        notes.append("force rows backed off between samples: " + "; ".join(
            f"{r['backoff_N']:.3g} N -> worst margin {r['min_margin']:.3g} N"
            for r in backed))
    success = bool(stats.get("success", False))
    status = ("solved" if checked.passed else "unverified") if success else "failed"
    recorded = np.vstack([controls, np.zeros((1, controls.shape[1]))])
    times = float(trajectory.time[0]) + dt * np.arange(n + 1)
    meta = {"status": status, "objective": objective,
            "solver": {"name": "ipopt", "status": str(stats.get("return_status")),
                       "iterations": iterations, "solve_seconds": solve_seconds,
                       "rounds": rounds},
            "optimized_from": {"duration": trajectory.duration, "status": trajectory.status,
                               "planner": trajectory.metadata.get("planner"), "file": source,
                               "duration_retimed": _json_float(duration_retimed)},
            "optimization": {"n_intervals": n, "start": start, "end": end,
                             "min_normal": limits.min_normal,
                             "friction_scale": limits.friction_scale, "rho": rho,
                             "goal": goal.tolist(), "goal_radius": radius,
                             "verification": checked.as_dict(), "notes": notes}}
    for key in ("planner", "metric", "scenario", "seed", "variant", "goal", "planner_config"):
        if key in trajectory.metadata:
            meta.setdefault(key, trajectory.metadata[key])
    optimised = record_trajectory(robot, terrain, knots, recorded, times, info.grid, cwc,
                                  metadata=meta)
    return OptimizeResult(
        status=status, solver_status=str(stats.get("return_status")), verified=checked.passed,
        trajectory=optimised, duration_before=trajectory.duration,
        duration_retimed=duration_retimed, duration_after=duration, objective=objective,
        min_slack=problem.min_slack(w), min_margin=checked.min_margin, verification=checked,
        solve_seconds=solve_seconds, build_seconds=build_seconds,
        iterations=iterations, n_variables=int(w.size),
        n_constraints=int(bounds["lbg"].size), n_intervals=n,
        retimed=reference if math.isfinite(duration_retimed) else None, notes=tuple(notes))


class _Problem:
    """The NLP of :func:`optimize_trajectory`: variables, constraints, warm start, unpacking."""

    def __init__(self, model: SymbolicModel, robot: Robot, terrain: Terrain, n: int, rho: float,
                 limits: Limits, objective: str, stability_weight: float, smoothing: float,
                 t_ref: float, v_min: float, t_planned: float):
        self.model, self.robot, self.terrain, self.n = model, robot, terrain, n
        self.rho, self.limits, self.objective = rho, limits, objective
        self.stability_weight, self.smoothing, self.t_ref = stability_weight, smoothing, t_ref
        self.v_min = v_min
        self.t_max = t_ref if objective != "stability" else max(t_ref, t_planned)
        self.weight = robot.total_mass * float(-GRAVITY[2])
        self.n_contacts = robot.wheels.n
        key = carry_key(self.n_contacts, robot.wheels.carries)
        self.carried = carried_columns(key, lateral=True)  # (n_C,): the others fixed at 0
        self.layout = _layout(n, model.n_x, model.n_u, self.carried.shape[0],
                              objective != "time")
        rows = constraint_rows("cwc", rho, self.n_contacts, key)
        self.friction_rows = rows[~normal_rows(rows, self.n_contacts)]  # (16, 12) for 4 wheels

    # ---------------------------------------------------------------------------------
    def _interval_function(self, with_slack: bool) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        """Every constraint of one interval as a CasADi function of one vector, and its bounds.

        Input ``z = (T, X_k, X_k+1, q_k, q_k+1, u_k, q_m, C_start, C_mid, C_end[, s])``,
        forces scaled by the weight (:meth:`_interval_index` picks it out of ``w``); output:
        the exact-channel defects, the Hermite-Simpson defect of ``(x, y)``, the midpoint's
        posture residual, then per force point ``A C - D`` (scaled), the friction rows
        (``+ s``) and, with a slack, ``N - N_min - s``.
        """
        model, n_arm, n_x = self.model, self.model.n_arm, self.model.n_x
        n_c, n_rows, n_w = self.carried.shape[0], self.friction_rows.shape[0], self.n_contacts
        sizes = [1, n_x, n_x, 3, 3, model.n_u, 3, n_c, n_c, n_c] + ([1] if with_slack else [])
        z = ca.SX.sym("z", sum(sizes))
        split = ca.vertsplit(z, np.cumsum([0, *sizes]).tolist())
        duration, x0, x1, q0, q1, u, qm, *forces = split[:10]
        slack = split[10] if with_slack else 0
        dt = duration / self.n
        heading, v, rate, angles, arm_rates = _hold(x0, u, dt, n_arm)
        parts = [x1[2:] - ca.vertcat(heading, v, rate, angles, arm_rates)]
        f0, f1 = _unicycle(x0, q0[2]), _unicycle(x1, q1[2])
        xy_mid = 0.5 * (x0[0:2] + x1[0:2]) + dt / 8.0 * (f0 - f1)
        mid = ca.vertcat(xy_mid, *_hold(x0, u, dt / 2.0, n_arm))
        parts.append(x1[0:2] - x0[0:2] - dt / 6.0 * (f0 + 4.0 * _unicycle(mid, qm[2]) + f1))
        parts.append(model.residual(qm, mid[0:3]))
        lower = [np.zeros(n_x + 3)]
        upper = [np.zeros(n_x + 3)]
        kinds = [np.zeros(n_x + 3, dtype=int)]  # 0 equality, 1 pyramid row, 2 normal floor
        rows = ca.DM(self.friction_rows)
        floor = self.limits.min_normal / self.weight
        for (xs, qs), c in zip(((x0, q0), (mid, qm), (x1, q1)), forces, strict=True):
            _, matrix, wrench = model.knot(xs, qs, u)
            parts += [matrix @ c - wrench / self.weight, rows @ c + slack]
            lower += [np.zeros(6), np.full(n_rows, -np.inf)]
            upper += [np.zeros(6), np.zeros(n_rows)]
            kinds += [np.zeros(6, dtype=int), np.ones(n_rows, dtype=int)]
            if with_slack:
                parts.append(c[n_w:2 * n_w] - floor - slack)
                lower.append(np.zeros(n_w))
                upper.append(np.full(n_w, np.inf))
                kinds.append(np.full(n_w, 2))
        function = ca.Function("interval", [z], [ca.vertcat(*parts)])
        self._kinds = np.concatenate(kinds)
        return function, np.concatenate(lower), np.concatenate(upper)

    def _interval_index(self, k: int) -> np.ndarray:
        """Where interval ``k``'s ``z`` (:meth:`_interval_function`) sits in ``w``."""
        lay = self.layout
        parts = [[lay.duration], lay.states[k], lay.states[k + 1], lay.postures[k],
                 lay.postures[k + 1], lay.controls[k], lay.mid_postures[k], *lay.forces[k]]
        if lay.slack is not None:
            parts.append([lay.slack])
        return np.concatenate([np.asarray(p, dtype=int).ravel() for p in parts])

    def build(self, start_state: np.ndarray, start_speeds: np.ndarray | None,
              end_speeds: np.ndarray | None, goal: np.ndarray, radius: float
              ) -> tuple[dict[str, Any], dict[str, np.ndarray], dict[str, Any]]:
        """The CasADi NLP, its bounds (``lbx, ubx, lbg, ubg``) and solver options.

        The constraints are three small functions repeated over the decision vector (an
        interval, a knot's posture, the goal), their exact sparse Jacobian and Hessian of the
        Lagrangian assembled by :mod:`mm_fac.optimize.assembly`.
        """
        lay, model, n = self.layout, self.model, self.n
        with_slack = lay.slack is not None
        interval, lower, upper = self._interval_function(with_slack)
        q, p = ca.SX.sym("q", 3), ca.SX.sym("p", 3)
        knot = ca.Function("knot_posture", [ca.vertcat(q, p)], [model.residual(q, p)])
        xy = ca.SX.sym("xy", 2)
        reach = ca.Function("goal", [xy], [ca.sumsqr(xy - ca.DM(goal))])
        pieces = [
            Piece(interval, np.array([self._interval_index(k) for k in range(n)])),
            Piece(knot, np.column_stack([lay.postures, lay.states[:, 0:3]])),
            Piece(reach, lay.states[n:, 0:2]),
        ]
        symbols = ca.SX.sym("w", lay.size)
        objective_sx = self._objective(symbols)
        hessian = ca.evalf(ca.hessian(objective_sx, symbols)[0])
        w, g, jac_g, hess_lag = derivatives(pieces, lay.size, hessian)
        lbg = np.concatenate([np.tile(lower, n), np.zeros(3 * (n + 1)), [-np.inf]])
        ubg = np.concatenate([np.tile(upper, n), np.zeros(3 * (n + 1)), [radius**2]])
        lbx, ubx = np.full(lay.size, -np.inf), np.full(lay.size, np.inf)
        lbx[lay.duration], ubx[lay.duration] = self.t_ref / 100.0, self.t_max
        if with_slack:
            lbx[lay.slack] = 0.0  # the rows must hold: s is their least slack, not a relaxation
        # N_i >= N_min as bounds too (implied by the slack rows, s >= 0): the interior point
        # then keeps every iterate's normal forces inside, which it needs to converge
        lbx[self._normal_forces()] = self.limits.min_normal / self.weight
        lbx[lay.forces[:, :, ~self.carried]] = ubx[lay.forces[:, :, ~self.carried]] = 0.0
        self._state_bounds(lbx, ubx, start_state, start_speeds, end_speeds)
        nlp = {"x": w, "f": self._objective(w), "g": g}
        self.time_nlp = {"x": w, "f": self._objective(w, "time"), "g": g}
        self._row_kinds = np.concatenate([np.tile(self._kinds, n), np.zeros(3 * (n + 1) + 1,
                                                                           dtype=int)])
        return (nlp, {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg},
                {"jac_g": jac_g, "hess_lag": hess_lag})

    def with_backoff(self, bounds: dict[str, np.ndarray], backoff: float
                     ) -> dict[str, np.ndarray]:
        """``bounds`` with every pyramid and floor row tightened by ``backoff`` [share of m g].

        The rows hold at the force points only; a backoff keeps the states between them
        (which the independent check samples) inside too.
        """
        out = {k: v.copy() for k, v in bounds.items()}
        out["ubg"][self._row_kinds == 1] = -backoff
        out["lbg"][self._row_kinds == 2] = backoff
        out["lbx"][self._normal_forces()] = self.limits.min_normal / self.weight + backoff
        return out

    def _normal_forces(self) -> np.ndarray:
        """Where the normal forces ``N_i`` of every force point sit in ``w``."""
        n = self.n_contacts
        return self.layout.forces[:, :, n:2 * n]

    def _state_bounds(self, lbx: np.ndarray, ubx: np.ndarray, start_state: np.ndarray,
                      start_speeds: np.ndarray | None, end_speeds: np.ndarray | None) -> None:
        lay, robot, limits = self.layout, self.robot, self.limits
        n_arm = robot.n_arm
        states = lay.states
        lbx[states[:, 3]] = self.v_min
        if limits.max_speed is not None:
            lbx[states[:, 3]] = np.maximum(self.v_min, -limits.max_speed)
            ubx[states[:, 3]] = limits.max_speed
        if limits.max_heading_rate is not None:
            lbx[states[:, 4]], ubx[states[:, 4]] = -limits.max_heading_rate, \
                limits.max_heading_rate
        if n_arm:
            rate_limit = (robot.arm_velocity_limit if limits.arm_velocity is None
                          else np.broadcast_to(np.asarray(limits.arm_velocity, float), (n_arm,)))
            for j in range(n_arm):
                lbx[states[:, 5 + j]], ubx[states[:, 5 + j]] = robot.arm_lower[j], \
                    robot.arm_upper[j]
                if rate_limit[j] > 0 and np.isfinite(rate_limit[j]):
                    lbx[states[:, 5 + n_arm + j]] = -rate_limit[j]
                    ubx[states[:, 5 + n_arm + j]] = rate_limit[j]
        for column, limit in ((0, limits.max_vdot), (1, limits.max_heading_accel),
                              *((2 + j, limits.max_arm_accel) for j in range(n_arm))):
            if limit is not None:
                lbx[lay.controls[:, column]], ubx[lay.controls[:, column]] = -limit, limit
        fixed = [0, 1, 2, *range(5, 5 + n_arm)]  # position, heading, arm angles
        lbx[states[0, fixed]] = ubx[states[0, fixed]] = start_state[fixed]
        speeds = [3, 4, *range(5 + n_arm, 5 + 2 * n_arm)]
        for k, values in ((0, start_speeds), (-1, end_speeds)):
            if values is not None:
                lbx[states[k, speeds]] = ubx[states[k, speeds]] = values
        if start_speeds is not None and start_speeds[0] < self.v_min:
            raise InputError(f"the start speed v = {start_speeds[0]:g} m/s is below the "
                             f"planner's v_min = {self.v_min:g} m/s")

    def _objective(self, w: Any, objective: str | None = None) -> Any:
        """The objective (module docstring) of the decision vector ``w`` (SX or MX).

        ``objective`` defaults to the problem's; its Hessian is the smoothing term's for
        every objective (the others are linear), so one ``hess_lag`` serves them all.
        """
        lay = self.layout
        objective = self.objective if objective is None else objective
        duration = w[lay.duration]
        terms: Any = 0
        if objective in ("time", "mixed"):
            terms += duration / self.t_ref
        if objective == "stability":
            terms -= w[lay.slack]
        elif objective == "mixed":
            terms -= self.stability_weight * w[lay.slack]
        if self.smoothing > 0 and self.n > 1:
            controls = ca.reshape(w[lay.controls.ravel().tolist()], self.model.n_u, self.n)
            jumps = (controls[:, 1:] - controls[:, :-1]) / _CONTROL_SCALE
            terms += self.smoothing / self.n * ca.sumsqr(jumps)
        return terms

    # ---------------------------------------------------------------------------------
    def warm_start(self, reference: Trajectory, t_ref: float) -> np.ndarray:
        """Initial guess from ``reference`` resampled at the knots (module docstring)."""
        lay, n, robot = self.layout, self.n, self.robot
        n_arm = robot.n_arm
        dt = t_ref / n
        knot_times = dt * np.arange(n + 1)
        states = _interpolate(reference, knot_times)
        speeds = states[:, [3, 4, *range(5 + n_arm, 5 + 2 * n_arm)]]
        controls = np.diff(speeds, axis=0) / dt
        guess = np.zeros(lay.size)
        guess[lay.duration] = t_ref
        guess[lay.states] = states
        offsets = robot.wheels
        pose = posture_mod.exact(self.terrain, offsets, states[:, 0], states[:, 1], states[:, 2])
        guess[lay.postures] = np.column_stack([pose.z, pose.roll, pose.pitch])
        guess[lay.controls] = controls
        mids = _interpolate(reference, knot_times[:-1] + dt / 2)
        pose = posture_mod.exact(self.terrain, offsets, mids[:, 0], mids[:, 1], mids[:, 2])
        guess[lay.mid_postures] = np.column_stack([pose.z, pose.roll, pose.pitch])
        points = [_state_of(row, n_arm) for k in range(n)
                  for row in (states[k], mids[k], states[k + 1])]
        forces = _warm_forces(robot, self.terrain, points, np.repeat(controls, 3, axis=0),
                              self.rho) / self.weight
        guess[lay.forces] = forces.reshape(n, 3, -1)
        slacks = [self._slack_of(f) for f in forces]
        if lay.slack is not None:
            guess[lay.slack] = min(slacks)
        return guess

    def _slack_of(self, scaled_forces: np.ndarray) -> float:
        pyramid = -(self.friction_rows @ scaled_forces)
        n = self.n_contacts
        normal = scaled_forces[n:2 * n] - self.limits.min_normal / self.weight
        return float(min(pyramid.min(), normal.min()))

    def min_slack(self, w: np.ndarray) -> float:
        """Smallest normalised slack over all force points of solution ``w``."""
        forces = w[self.layout.forces].reshape(-1, self.carried.shape[0])
        return float(min(self._slack_of(f) for f in forces))

    def unpack(self, w: np.ndarray) -> tuple[list[State], np.ndarray, float]:
        """Knot states, interval controls (N, n_u) and the duration [s] of solution ``w``."""
        n_arm = self.robot.n_arm
        knots = [_state_of(row, n_arm) for row in w[self.layout.states]]
        return knots, w[self.layout.controls], float(w[self.layout.duration])

