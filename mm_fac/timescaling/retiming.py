"""Re-timing a planned trajectory: rebuild its robot and settings, solve, record the result."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mm_fac.errors import InputError, TimeScalingError
from mm_fac.physics.contact import ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot
from mm_fac.stability.map import stability_map
from mm_fac.timescaling.path import PathSamples, PathSpline, path_from_trajectory
from mm_fac.timescaling.problem import Limits, TimeScalingProblem, constraint_coefficients
from mm_fac.timescaling.solvers import (
    TimeScalingSolution,
    feasible_range,
    save_failure,
    solve_casadi,
    solve_toppra,
    traversal_times,
)
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain

BOUNDARY = ("auto", "original", "rest", "free")
GRID_PER_STEP = 4
"""Default grid points per planned step (``n_grid="auto"``: at least 100)."""


def planned_path_speed(trajectory: Trajectory, path: PathSpline, samples: PathSamples,
                       angle_length: float = 0.5) -> np.ndarray:
    """``sd`` of the planned timing at the path's knots (least squares on the velocities)."""
    planned = np.column_stack([trajectory.v, trajectory.heading_rate,
                               trajectory.arm_rates])[path.state_index]
    weight = np.concatenate([[1.0], np.full(planned.shape[1] - 1, angle_length)])
    num = np.sum(planned * samples.velocity * weight**2, axis=1)
    den = np.sum((samples.velocity * weight)**2, axis=1)
    return np.where(den > 1e-18, num / np.where(den > 1e-18, den, 1.0), 0.0)


@dataclass(frozen=True)
class RetimeResult:
    """A re-timed trajectory and everything needed to inspect it.

    Attributes
    ----------
    trajectory : the re-timed :class:`~mm_fac.trajectory.Trajectory` (states at the grid)
    original_duration : the planned duration [s]
    problem : the constraint coefficients and end conditions
    solution : the CasADi/IPOPT optimum
    toppra : the TOPP-RA solution when checked, else ``None``
    samples : the path at the grid points
    controls : (N + 1, n_u) controls at each grid point (the last one the arriving control;
        the trajectory's final row is zero by :class:`Trajectory`'s convention)
    planned_s, planned_sd : ``s`` and ``sd`` of the planned states (for plots)
    notes : adjustments made to ``"auto"`` end speeds
    """

    trajectory: Trajectory
    original_duration: float
    problem: TimeScalingProblem
    solution: TimeScalingSolution
    toppra: TimeScalingSolution | None
    samples: PathSamples
    controls: np.ndarray
    planned_s: np.ndarray
    planned_sd: np.ndarray
    notes: tuple[str, ...] = ()
    """What ``"auto"`` ends changed (e.g. a planned end speed that is infeasible)."""

    def tightest(self) -> dict[str, Any]:
        """The constraint that binds at most grid points, and where.

        Returns ``name``, ``count`` (grid points where it is the tightest row), ``s_first``,
        ``s_last``, ``fraction`` of the grid, ``s_min_slack`` (where its scaled slack is least).
        """
        a, b, c = self.problem.scaled()
        x = self.solution.x
        values = (np.maximum(a * self.problem.controls(x)[:, None],
                             a * self.problem.arriving_controls(x)[:, None])
                  + b * x[:, None] + c)
        active = np.argmax(values, axis=1)
        counts = np.bincount(active, minlength=len(self.problem.names))
        row = int(np.argmax(counts))
        where = np.flatnonzero(active == row)
        s = self.problem.gridpoints
        return {"name": self.problem.names[row], "count": int(counts[row]),
                "fraction": float(counts[row] / len(s)), "s_first": float(s[where[0]]),
                "s_last": float(s[where[-1]]),
                "s_min_slack": float(s[int(np.argmax(values[:, row]))])}


def _boundary_x(which: str, option: str | float, planned_sd: float) -> float:
    if isinstance(option, int | float) and not isinstance(option, bool):
        if not (np.isfinite(option) and option >= 0):
            raise InputError(f"{which} path speed must be >= 0, got {option!r}")
        return float(option) ** 2
    if option in ("original", "auto"):
        return max(planned_sd, 0.0) ** 2
    if option == "rest":
        return 0.0
    if option == "free":
        return float("nan")
    raise InputError(f"{which} must be one of {BOUNDARY} or a path speed sd >= 0, got {option!r}")


def _auto_ends(problem: TimeScalingProblem, start: str | float, end: str | float,
               notes: list[str]) -> TimeScalingProblem:
    """``"auto"`` ends: the planned speed if feasible, else the nearest feasible one.

    The start is settled first (an ``"auto"`` end free meanwhile), then the end given that
    start. A clipped speed is moved 1e-6 of the feasible range inside it, off the boundary.
    If nothing is feasible the problem is returned as is, for :func:`solve_casadi`'s
    diagnosis.
    """
    planned = {"start": problem.x_start, "end": problem.x_end}
    ends = dict(planned)
    if end == "auto":
        ends["end"] = np.nan
    for which, option in (("start", start), ("end", end)):
        if option != "auto":
            continue
        idx = 0 if which == "start" else problem.n_points - 1
        span = feasible_range(problem.with_ends(np.nan if which == "start" else ends["start"],
                                                np.nan if which == "end" else ends["end"]),
                              idx)
        value = planned[which]
        if span is None:
            return problem
        lo, hi = span
        if lo - 1e-12 <= value <= hi + 1e-12:
            ends[which] = value
            continue
        inside = 1e-6 * (hi - lo)
        ends[which] = float(np.clip(value, lo + inside, hi - inside))
        notes.append(f"planned {which} speed sd = {np.sqrt(value):.4g} is infeasible at "
                     f"s = {problem.gridpoints[idx]:.4g} (feasible: sd in [{np.sqrt(lo):.4g}, "
                     f"{np.sqrt(hi):.4g}]); using sd = {np.sqrt(ends[which]):.4g}")
    return problem.with_ends(ends["start"], ends["end"])


def _contact_context(robot: Robot, terrain: Terrain, samples: PathSamples,
                     contact_model: ContactModel, error: TimeScalingError) -> str:
    """Why the contact model fails at the diagnosed grid points (rank of ``A`` changes)."""
    points = error.details.get("no_speed_points") or []
    if not points:
        return ""
    k = int(points[0])
    forces = stability_map(robot, terrain, samples.state(k, 0.0), contact_model).forces
    neighbours = [j for j in (k - 1, k + 1) if 0 <= j < samples.n and j not in points]
    ranks = [stability_map(robot, terrain, samples.state(j, 0.0), contact_model).forces.rank
             for j in neighbours]
    sigma = forces.singular_values
    n = forces.n_contacts
    text = (f". The contact matrix A there has rank {forces.rank} (sigma_min / sigma_max = "
            f"{sigma[-1] / sigma[0]:.4g}, rcond = {contact_model.rcond:g}); at rest its wheel "
            f"forces are N = {np.round(forces.offset[n:2 * n], 1).tolist()} N")
    if ranks and any(r != forces.rank for r in ranks):
        text += (f", while the neighbouring grid points have rank {ranks}: the truncated "
                 "pseudo-inverse switches rank along the path, and the planned states on "
                 "either side do not see it")
    return text


def retime(
    trajectory: Trajectory, robot: Robot | None = None, terrain: Terrain | None = None, *,
    n_grid: int | str = "auto", parameter: str = "arclength", limits: Limits | None = None,
    start: str | float = "auto", end: str | float = "auto", check: str | None = None,
    check_tolerance: float = 0.01, failure_dir: str | os.PathLike[str] | None = None,
    source: str | None = None,
) -> RetimeResult:
    """The fastest timing of ``trajectory``'s path within the stability constraints.

    Parameters
    ----------
    trajectory : Trajectory
        The planned trajectory (its metadata gives robot, terrain and settings if not passed).
    robot, terrain : optional
        Override what the metadata says.
    n_grid : int or "auto"
        Grid points along ``s`` (>= 3); ``"auto"``: :data:`GRID_PER_STEP` per planned step,
        at least 100. The spline's curvature changes from step to step; a coarser grid
        lets the discrete optimum depend on where its points fall.
    parameter : str
        Path parameter, ``"arclength"`` or ``"time"`` (:func:`path_from_trajectory`).
    limits : Limits, optional
        Margins, friction scale, speed and acceleration limits.
    start, end : str or float
        ``"original"`` (the planned speed there, an error if it is infeasible), ``"auto"``
        (the planned speed if feasible, else the nearest feasible speed; what was used is in
        ``metadata["timescaling"]["start_sd"/"end_sd"]`` and :attr:`RetimeResult.notes`),
        ``"rest"``, ``"free"``, or a path speed ``sd``.
    check : str, optional
        ``"toppra"``: also solve with TOPP-RA (:func:`solve_toppra`).
    check_tolerance : float
        Largest relative difference of the CasADi and TOPP-RA durations accepted (1 %).
    failure_dir : path, optional
        Where a failed problem is saved.
    source : str, optional
        Recorded in ``metadata["retimed_from"]["file"]``.

    Raises
    ------
    TimeScalingError
        Solver failure, or CasADi and TOPP-RA disagreeing.
    InputError
        Bad options, or a robot/terrain that cannot be rebuilt from the metadata.
    """
    if not (n_grid == "auto" or (isinstance(n_grid, int) and not isinstance(n_grid, bool)
                                 and n_grid >= 3)):
        raise InputError(f"n_grid must be an integer >= 3 or 'auto', got {n_grid!r}")
    if check not in (None, "toppra"):
        raise InputError(f"check must be None or 'toppra', got {check!r}")
    meta = trajectory.metadata
    info = trajectory.info
    robot, terrain = info.rebuild(robot, terrain)
    contact_model = info.contact
    limits = Limits() if limits is None else limits
    path = path_from_trajectory(trajectory, parameter)
    if n_grid == "auto":
        n_grid = max(100, GRID_PER_STEP * (path.knots.size - 1) + 1)
    grid_s = np.linspace(0.0, path.length, n_grid)
    samples = path.sample(terrain, robot.wheels, grid_s)
    at_knots = path.sample(terrain, robot.wheels, path.knots)
    planned_sd = planned_path_speed(trajectory, path, at_knots)
    problem = constraint_coefficients(robot, terrain, samples, contact_model, limits).with_ends(
        _boundary_x("start", start, planned_sd[0]), _boundary_x("end", end, planned_sd[-1]))
    notes: list[str] = []
    problem = _auto_ends(problem, start, end, notes)
    try:
        solution = solve_casadi(problem, failure_dir)
    except TimeScalingError as error:
        extra = _contact_context(robot, terrain, samples, contact_model, error)
        if not extra:
            raise
        raise TimeScalingError(error.reason + extra, error.problem_path, error.status,
                               error.details) from None
    checked = None
    if check == "toppra":
        checked = solve_toppra(problem.with_ends(solution.x[0], solution.x[-1]), failure_dir)
        ratio = solution.duration / checked.duration
        if abs(ratio - 1.0) > check_tolerance:
            raise TimeScalingError(
                f"CasADi ({solution.duration:.6g} s) and TOPP-RA ({checked.duration:.6g} s) "
                f"durations differ by {100 * abs(ratio - 1):.3g} % (> {100 * check_tolerance}"
                " %)", save_failure(problem, failure_dir), "check-failed")

    n_u = 2 + robot.n_arm
    sd, sdd = solution.sd, problem.controls(solution.x)
    controls = np.array([samples.control(k, sd[k], sdd[k], n_u) for k in range(n_grid)])
    states = [samples.state(k, sd[k]) for k in range(n_grid)]
    times = traversal_times(grid_s, solution.x) + float(trajectory.time[0])
    recorded = controls.copy()
    recorded[-1] = 0.0
    extra = {
        "status": solution.status,
        "solver": {"name": solution.solver, "solve_seconds": solution.solve_seconds,
                   **solution.stats},
        "retimed_from": {"duration": trajectory.duration, "status": trajectory.status,
                         "planner": meta.get("planner"), "metric": meta.get("metric"),
                         "file": source},
        "timescaling": {"n_grid": n_grid, "parameter": parameter, "limits": asdict(limits),
                        "start": start, "end": end, "duration": solution.duration,
                        "start_sd": float(np.sqrt(problem.x_start))
                        if np.isfinite(problem.x_start) else None,
                        "end_sd": float(np.sqrt(problem.x_end))
                        if np.isfinite(problem.x_end) else None, "notes": notes,
                        "max_slip": float(np.max(samples.slip)),
                        "toppra_duration": None if checked is None else checked.duration},
    }
    for key in ("planner", "metric", "scenario", "seed", "variant"):
        if key in meta:
            extra[key] = meta[key]
    retimed = record_trajectory(robot, terrain, states, recorded, times, info.grid,
                                contact_model, metadata=extra)
    return RetimeResult(trajectory=retimed, original_duration=trajectory.duration,
                        problem=problem, solution=solution, toppra=checked, samples=samples,
                        controls=controls, planned_s=path.knots, planned_sd=planned_sd,
                        notes=tuple(notes))
