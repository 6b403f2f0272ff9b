r"""Solvers of a :class:`~mm_fac.timescaling.problem.TimeScalingProblem`: CasADi and TOPP-RA.

**Solve.** With ``x = sd^2`` piecewise linear in ``s`` on the grid ``s_0 < ... < s_N``,
``sdd_i = (x_{i+1} - x_i) / (2 Delta_i)`` on interval ``i`` and the traversal time is
``sum_i 2 Delta_i / (sqrt(x_i) + sqrt(x_{i+1}))``, convex in ``x``. ``sdd_i`` is constant on
interval ``i``, so its constraints hold at both of its ends: grid point ``i`` with
``(sdd_i, x_i)`` and grid point ``i + 1`` with ``(sdd_i, x_{i+1})`` (every interior point
with its leaving and its arriving control). Imposing only the leaving control lets the
optimum zig-zag ``x`` from point to point (``sdd`` alternating in sign) to a timing the
continuous path does not have, and TOPP-RA's greedy pass then disagrees with IPOPT.

Before IPOPT, an LP (HiGHS) checks that some ``x`` is feasible (:func:`diagnose`); if none
is, the error names the grid points and rows that cannot be met (the least total violation),
and whether the requested start or end speed is the cause (with the feasible range).
CasADi + IPOPT minimise the time (:func:`solve_casadi`); TOPP-RA's reachability analysis on
the same coefficients is the independent cross-check (:func:`solve_toppra`).
"""

from __future__ import annotations

import logging
import os
import pathlib
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mm_fac.errors import TimeScalingError
from mm_fac.timescaling.problem import TimeScalingProblem

X_MAX = 1e6
"""Upper bound on ``sd^2``; an optimum reaching it means the problem is unbounded."""
_SQRT_EPS = 1e-12  # regularises sqrt(x) at x = 0 in IPOPT's objective
_CONST_ROW = 1e-12  # a normalised row with |a|, |b| below this is a constant


@dataclass(frozen=True)
class TimeScalingSolution:
    """An optimal ``x = sd^2`` on the grid and how it was found.

    Attributes
    ----------
    x : (N + 1,) ``sd^2`` [1/s^2]
    duration : traversal time [s]
    solver : ``"casadi-ipopt"`` or ``"toppra"``
    status : ``"optimal"``, ``"acceptable"`` (IPOPT's acceptable level) or toppra's code
    solve_seconds : wall time of the solve [s]
    stats : solver statistics (JSON-ready)
    """

    x: np.ndarray
    duration: float
    solver: str
    status: str
    solve_seconds: float
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def sd(self) -> np.ndarray:
        """``ds/dt`` at the grid points."""
        return np.sqrt(np.maximum(self.x, 0.0))


def traversal_times(gridpoints: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Time at each grid point [s]: ``sum 2 Delta_i / (sqrt(x_i) + sqrt(x_{i+1}))``."""
    sd = np.sqrt(np.maximum(np.asarray(x, float), 0.0))
    denom = sd[:-1] + sd[1:]
    with np.errstate(divide="ignore"):
        steps = np.where(denom > 0, 2.0 * np.diff(gridpoints) / np.where(denom > 0, denom, 1),
                         np.inf)
    return np.concatenate([[0.0], np.cumsum(steps)])


def save_failure(problem: TimeScalingProblem, failure_dir: str | os.PathLike[str] | None
                  ) -> str:
    """Save ``problem`` (``.npz``) to reproduce a failure; returns the file's path."""
    folder = pathlib.Path(tempfile.gettempdir() if failure_dir is None else failure_dir)
    folder.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(prefix="mm_fac_timescaling_", suffix=".npz", dir=folder)
    os.close(handle)
    problem.save(name)
    return name


def _interval_rows(problem: TimeScalingProblem) -> tuple[np.ndarray, ...]:
    """Rows of each interval ``i`` over ``(sdd_i, x_i)``: its start point's and its end point's.

    Returns ``(a, b, c)`` of shape ``(N, 2 m)`` (scaled, start rows first) and ``point``
    ``(2 m,)``-offsets: column ``j < m`` is row ``j`` at point ``i``, ``j >= m`` row ``j - m``
    at point ``i + 1``. Point ``i + 1`` with ``x_{i+1} = x_i + 2 Delta_i sdd_i`` gives
    ``(a + 2 Delta_i b) sdd_i + b x_i + c``.
    """
    a, b, c = problem.scaled()
    delta = np.diff(problem.gridpoints)[:, None]
    return (np.hstack([a[:-1], a[1:] + 2 * delta * b[1:]]), np.hstack([b[:-1], b[1:]]),
            np.hstack([c[:-1], c[1:]]))


@dataclass(frozen=True)
class _System:
    """Scaled constraints as ``matrix @ x + offset <= 0``, each row's grid point and name."""

    matrix: np.ndarray
    offset: np.ndarray
    point: np.ndarray
    row: np.ndarray
    arriving: np.ndarray
    scale: np.ndarray
    """Physical size of a unit of the scaled row ([N] for forces)."""


def _linear_system(problem: TimeScalingProblem) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Scaled constraints as ``M x + c <= 0`` over ``x`` (dropping constant rows)."""
    system, constant_bad = _system(problem)
    return system.matrix, system.offset, constant_bad


def _system(problem: TimeScalingProblem) -> tuple[_System, list[int]]:
    a, b, c = problem.scaled()
    raw_scale = np.maximum(np.maximum(np.abs(problem.a), np.abs(problem.b)), np.abs(problem.c))
    raw_scale = np.where(raw_scale > 0, raw_scale, 1.0)
    n, m = problem.n_points, a.shape[1]
    delta = np.diff(problem.gridpoints)
    blocks, offsets, points, rows, arriving, scales = [], [], [], [], [], []
    constant_bad: list[int] = []
    for i in range(n):
        varying = (np.abs(a[i]) > _CONST_ROW) | (np.abs(b[i]) > _CONST_ROW)
        if np.any(c[i][~varying] > 1e-12):
            constant_bad.append(i)
        for j0, j1, arrive in ((i, i + 1, False), (i - 1, i, True)):
            if j0 < 0 or j1 >= n:
                continue
            d = delta[j0]
            block = np.zeros((m, n))
            block[:, j0] += -a[i] / (2 * d)
            block[:, j1] += a[i] / (2 * d)
            block[:, i] += b[i]
            # an arriving copy of a row without sdd duplicates the leaving one
            keep = varying if not (arrive and i < n - 1) else \
                varying & (np.abs(a[i]) > _CONST_ROW)
            blocks.append(block[keep])
            offsets.append(c[i][keep])
            points.append(np.full(int(keep.sum()), i))
            rows.append(np.flatnonzero(keep))
            arriving.append(np.full(int(keep.sum()), arrive))
            scales.append(raw_scale[i][keep])
    system = _System(np.vstack(blocks), np.concatenate(offsets), np.concatenate(points),
                     np.concatenate(rows), np.concatenate(arriving), np.concatenate(scales))
    return system, constant_bad


def _bounds(problem: TimeScalingProblem) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = np.zeros(problem.n_points), np.full(problem.n_points, X_MAX)
    for idx, value in ((0, problem.x_start), (-1, problem.x_end)):
        if np.isfinite(value):
            lower[idx] = upper[idx] = value
    return lower, upper


def _lp(cost: np.ndarray, system: _System, lower: np.ndarray, upper: np.ndarray) -> Any:
    from scipy.optimize import linprog

    return linprog(cost, A_ub=system.matrix, b_ub=-system.offset,
                   bounds=list(zip(lower, upper, strict=True)), method="highs")


def feasible_range(problem: TimeScalingProblem, index: int) -> tuple[float, float] | None:
    """Least and largest feasible ``x = sd^2`` at grid point ``index`` (``None``: none)."""
    system, constant_bad = _system(problem)
    if constant_bad:
        return None
    lower, upper = _bounds(problem)
    cost = np.zeros(problem.n_points)
    cost[index] = 1.0
    lo, hi = _lp(cost, system, lower, upper), _lp(-cost, system, lower, upper)
    if lo.status != 0 or hi.status != 0:
        return None
    return float(lo.x[index]), float(hi.x[index])


def _rest_rows(problem: TimeScalingProblem, i: int) -> str:
    """The row that forbids rest at grid point ``i`` (the largest ``c``: the row at sd = 0)."""
    c = problem.c[i]
    j = int(np.argmax(c))
    if c[j] <= 0:
        return "standing still there is stable by itself"
    a = problem.a[i, j]
    need = ("no sdd helps (a = 0)" if abs(a) < 1e-12 else
            f"it needs sdd {'>=' if a < 0 else '<='} {-c[j] / a:.4g}")
    return (f"at sd = 0 the tightest row is {problem.names[j]!r} with c = {c[j]:+.4g} > 0 "
            f"(unstable at rest with zero acceleration; {need})")


def _end_message(problem: TimeScalingProblem, which: str, alone: bool
                 ) -> tuple[str, dict[str, Any]] | None:
    """Why the fixed ``which`` end speed is infeasible (``None`` if it is not the cause).

    ``alone``: with the other end free too (the speed is infeasible whatever the other end),
    else with the other end as requested.
    """
    idx = 0 if which == "start" else problem.n_points - 1
    value = problem.x_start if which == "start" else problem.x_end
    if not np.isfinite(value):
        return None
    if alone:
        freed = problem.with_ends(np.nan, np.nan)
    else:
        freed = problem.with_ends(*((np.nan, problem.x_end) if which == "start"
                                    else (problem.x_start, np.nan)))
    span = feasible_range(freed, idx)
    if span is None:
        return None
    lo, hi = span
    if lo - 1e-9 * max(1.0, lo) <= value <= hi + 1e-9 * max(1.0, hi):
        return None
    s_end = float(problem.gridpoints[idx])
    given = "" if alone else f" given the {'end' if which == 'start' else 'start'} speed"
    details = {"grid_points": [idx], "which": which, "requested_sd": float(np.sqrt(value)),
               "feasible_sd": [float(np.sqrt(lo)), float(np.sqrt(hi))]}
    if value == 0.0:
        message = (f"the robot cannot be at rest at the {which} (s = {s_end:.4g}){given}: "
                   f"{_rest_rows(problem, idx)}; {which} speeds sd in "
                   f"[{np.sqrt(lo):.4g}, {np.sqrt(hi):.4g}] are feasible (--{which} free / auto)")
    else:
        message = (f"the {which} speed sd = {np.sqrt(value):.4g} is infeasible at s = "
                   f"{s_end:.4g}{given}: the feasible {which} speed is sd in "
                   f"[{np.sqrt(lo):.4g}, {np.sqrt(hi):.4g}] (--{which} free / auto)")
    return message, details


def diagnose(problem: TimeScalingProblem) -> tuple[str, str, dict[str, Any]] | None:
    """Why no ``x = sd^2`` satisfies ``problem`` (``None`` if one does).

    Returns ``(status, message, details)``: ``status`` ``"infeasible-start"`` /
    ``"infeasible-end"`` when the requested end speed is the cause (the message gives the
    feasible range), else ``"infeasible"`` with the grid points, ``s`` and rows that cannot be
    met at the timing violating them least (an elastic LP; violations in the rows' units).
    """
    problem.check_finite()
    system, constant_bad = _system(problem)
    s = problem.gridpoints
    if constant_bad:
        i = constant_bad[0]
        j = int(np.argmax(problem.c[i]))
        return ("infeasible", f"a speed-independent constraint is violated at grid point(s) "
                f"{constant_bad[:10]} (s = {s[i]:.4g}): {problem.names[j]!r} with c = "
                f"{problem.c[i, j]:+.4g} at any speed; no timing is feasible",
                {"grid_points": [int(k) for k in constant_bad], "rows": [problem.names[j]]})
    lower, upper = _bounds(problem)
    if _lp(np.zeros(problem.n_points), system, lower, upper).status == 0:
        return None
    free = problem.with_ends(np.nan, np.nan)
    if _lp(np.zeros(problem.n_points), system, *_bounds(free)).status == 0:
        for which in ("start", "end"):
            found = _end_message(problem, which, True)
            if found is not None:
                return (f"infeasible-{which}", found[0], found[1])
        both = [(w, f) for w in ("end", "start")
                if (f := _end_message(problem, w, False)) is not None]
        if both:
            which, (message, details) = both[0]
            message = " or ".join(f[0] for _, f in both)
            return (f"infeasible-{which}", message, details)
        return ("infeasible-ends", "the start and end speeds are each feasible but not together "
                "(the path is too short to change speed between them); free one end", {})
    # elastic LP: least total (scaled) violation, on the problem with free ends
    from scipy import sparse
    from scipy.optimize import linprog

    n, r = problem.n_points, system.matrix.shape[0]
    lo_f, hi_f = _bounds(free)
    res = linprog(np.concatenate([np.zeros(n), np.ones(r)]),
                  A_ub=sparse.hstack([sparse.csr_matrix(system.matrix), -sparse.eye(r)]),
                  b_ub=-system.offset,
                  bounds=[*zip(lo_f, hi_f, strict=True), *[(0.0, None)] * r], method="highs")
    mvc = max_velocity_curve(problem)
    dead = np.flatnonzero(np.isnan(mvc))
    details: dict[str, Any] = {"no_speed_points": [int(k) for k in dead]}
    parts = []
    if dead.size:
        k = int(dead[0])
        parts.append(f"at {dead.size} grid point(s) no speed and acceleration meets the "
                     f"constraints at all, first at grid point {k} (s = {s[k]:.4g}); "
                     + _rest_rows(problem, k))
    if res.status == 0:
        slack = res.x[n:] * system.scale
        order = np.argsort(-slack)
        order = order[slack[order] > 1e-7 * np.maximum(system.scale[order], 1.0)]
        worst = []
        for q in order[:5]:
            worst.append({"grid_point": int(system.point[q]), "s": float(s[system.point[q]]),
                          "row": problem.names[int(system.row[q])],
                          "control": "arriving" if system.arriving[q] else "leaving",
                          "violation": float(slack[q])})
        details["violations"] = worst
        details["grid_points"] = sorted({w["grid_point"] for w in worst})
        if worst and not dead.size:
            w = worst[0]
            parts.append(f"the least-violating timing still breaks {w['row']!r} by "
                         f"{w['violation']:.4g} at grid point {w['grid_point']} (s = "
                         f"{w['s']:.4g}, {w['control']} sdd)" + (
                             f"; also at s = {sorted({v['s'] for v in worst[1:]})[:4]}"
                             if len(worst) > 1 else ""))
    else:
        details["grid_points"] = [int(k) for k in dead]
    return ("infeasible", "no timing of this path is feasible: " + "; ".join(parts), details)


def solve_casadi(problem: TimeScalingProblem, failure_dir: str | os.PathLike[str] | None = None,
                 ipopt_options: dict[str, Any] | None = None) -> TimeScalingSolution:
    """Minimise the traversal time over ``x = sd^2`` with IPOPT (convex; module docstring).

    Raises
    ------
    TimeScalingError
        Infeasible (the message says where and which constraint, from :func:`diagnose`) or
        failed solve, or an unbounded problem (``x`` reaching :data:`X_MAX`: give a speed
        limit); the problem is saved to ``failure_dir`` (default: the system's temporary
        folder) and the message names the file.
    """
    import casadi as ca

    found = diagnose(problem)
    if found is not None:
        status, message, details = found
        raise TimeScalingError(message, save_failure(problem, failure_dir), status, details)
    system, _ = _system(problem)
    matrix, offset = system.matrix, system.offset
    lower, upper = _bounds(problem)
    n = problem.n_points
    x = ca.SX.sym("x", n)
    delta = np.diff(problem.gridpoints)
    # fmax: IPOPT relaxes the bound x >= 0 by bound_relax_factor, sqrt must stay real there
    root = ca.sqrt(ca.fmax(x, 0.0) + _SQRT_EPS)
    objective = ca.sum1(2.0 * ca.DM(delta) / (root[:-1] + root[1:]))
    constraints = ca.mtimes(ca.sparsify(ca.DM(matrix)), x)
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
               "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10,
               "ipopt.max_iter": 3000}
    options.update({f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()})
    solver = ca.nlpsol("timescaling", "ipopt", {"x": x, "f": objective, "g": constraints},
                       options)
    start = np.clip(np.full(n, 1e-2), lower, upper)
    t0 = time.perf_counter()
    result = solver(x0=start, lbx=lower, ubx=upper, lbg=-np.inf, ubg=-offset)
    seconds = time.perf_counter() - t0
    stats = solver.stats()
    return_status = str(stats.get("return_status"))
    info = {"return_status": return_status, "iterations": int(stats.get("iter_count", -1)),
            "t_wall_total": float(stats.get("t_wall_total", seconds)),
            "n_variables": n, "n_constraints": int(matrix.shape[0])}
    values = np.maximum(np.array(result["x"]).ravel(), 0.0)
    status = {"Solve_Succeeded": "optimal",
              "Solved_To_Acceptable_Level": "acceptable"}.get(return_status)
    violation = float(np.max(matrix @ values + offset, initial=0.0))
    if status is None or violation > 1e-6:
        raise TimeScalingError(
            f"IPOPT failed: {return_status} (max scaled violation {violation:.3g}) although "
            "an LP found a feasible timing", save_failure(problem, failure_dir), return_status)
    if np.max(values) > 0.5 * X_MAX:
        raise TimeScalingError(
            "the re-timing is unbounded (sd^2 reached its cap): set a speed limit",
            save_failure(problem, failure_dir), "unbounded")
    duration = float(traversal_times(problem.gridpoints, values)[-1])
    return TimeScalingSolution(x=values, duration=duration, solver="casadi-ipopt",
                               status=status, solve_seconds=seconds, stats=info)


def _toppra_rows(problem: TimeScalingProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each stage ``i``'s rows for TOPP-RA: those of its two grid points (:func:`_interval_rows`).

    TOPP-RA constrains stages ``0..N-1`` over ``(u_i, x_i)``; stage ``i`` gets the rows of
    point ``i`` and, through ``x_{i+1} = x_i + 2 Delta_i u_i``, those of point ``i + 1`` with
    the same ``u_i``, so both solvers see the same discrete problem (stage ``N`` is inactive:
    ``0 u + 0 x - 1 <= 0``). Rows are normalised to ``|(a, b)| = 1`` and speed-independent
    rows made inactive (checked by :func:`diagnose`): toppra's seidel LP misjudges feasibility
    with rows whose ``(a, b)`` are tiny next to ``c`` (a false "not controllable").
    """
    a, b, c = _interval_rows(problem)
    norm = np.hypot(a, b)
    live = norm > _CONST_ROW
    safe = np.where(live, norm, 1.0)
    a, b, c = np.where(live, a / safe, 0.0), np.where(live, b / safe, 0.0), \
        np.where(live, c / safe, -1.0)
    pad = np.zeros((1, a.shape[1]))
    return np.vstack([a, pad]), np.vstack([b, pad]), np.vstack([c, pad - 1.0])


def solve_toppra(problem: TimeScalingProblem,
                 failure_dir: str | os.PathLike[str] | None = None) -> TimeScalingSolution:
    """TOPP-RA (reachability analysis, seidel LP solver) on the same coefficients.

    TOPP-RA needs both end speeds: a free start or end raises :class:`TimeScalingError`; fix
    it first (e.g. to the CasADi optimum with :meth:`TimeScalingProblem.with_ends`). The
    grid points' rows are imposed as in :func:`solve_casadi` (see :func:`_toppra_rows`).
    """
    try:
        import toppra
        import toppra.algorithm
        from toppra.constraint import LinearConstraint
    except ImportError as error:  # pragma: no cover - optional dependency
        raise TimeScalingError(f"toppra is not installed ({error}); pip install toppra") \
            from None
    if not (np.isfinite(problem.x_start) and np.isfinite(problem.x_end)):
        raise TimeScalingError("TOPP-RA needs fixed start and end speeds (got a free end)")
    a, b, c = _toppra_rows(problem)

    class _Coefficients(LinearConstraint):
        def __init__(self) -> None:
            super().__init__()
            self.identical = True

        def compute_constraint_params(self, path: Any, gridpoints: np.ndarray,
                                      *args: Any, **kwargs: Any) -> tuple:
            m = a.shape[1]
            return a, b, c, np.eye(m), np.zeros(m), None, None

    grid = problem.gridpoints
    path = toppra.SplineInterpolator(grid, np.column_stack([grid, grid]))
    logging.getLogger("toppra").setLevel(logging.ERROR)
    algorithm = toppra.algorithm.TOPPRA([_Coefficients()], path, gridpoints=grid,
                                        solver_wrapper="seidel")
    t0 = time.perf_counter()
    _, sd, _ = algorithm.compute_parameterization(float(np.sqrt(problem.x_start)),
                                                  float(np.sqrt(problem.x_end)))
    seconds = time.perf_counter() - t0
    code = str(algorithm.problem_data.return_code)
    if sd is None or np.any(~np.isfinite(sd)):
        raise TimeScalingError(f"TOPP-RA failed: {code}", save_failure(problem, failure_dir),
                               code)
    x = np.asarray(sd, float) ** 2
    return TimeScalingSolution(x=x, duration=float(traversal_times(grid, x)[-1]),
                               solver="toppra", status=code, solve_seconds=seconds,
                               stats={"return_code": code})


def max_velocity_curve(problem: TimeScalingProblem) -> np.ndarray:
    """Largest ``x = sd^2`` at each grid point for which some ``sdd`` satisfies its rows.

    A 2-variable LP per grid point (scipy HiGHS); :data:`X_MAX` where nothing bounds it and
    ``nan`` where no ``x >= 0`` is feasible.
    """
    from scipy.optimize import linprog

    a, b, c = problem.scaled()
    out = np.empty(problem.n_points)
    for i in range(problem.n_points):
        res = linprog([0.0, -1.0], A_ub=np.column_stack([a[i], b[i]]), b_ub=-c[i],
                      bounds=[(None, None), (0.0, X_MAX)], method="highs")
        out[i] = res.x[1] if res.status == 0 else np.nan
    return out
