r"""Solvers of a :class:`~mm_fac.timescaling.problem.TimeScalingProblem`: CasADi and TOPP-RA.

**Solve.** With ``x = sd^2`` piecewise linear in ``s`` on the grid ``s_0 < ... < s_N``,
``sdd_i = (x_{i+1} - x_i) / (2 Delta_i)`` on interval ``i`` and the traversal time is
``sum_i 2 Delta_i / (sqrt(x_i) + sqrt(x_{i+1}))``, convex in ``x``; the constraints at grid
point ``i`` use ``(sdd_i, x_i)`` (the last point the arriving ``sdd_{N-1}``). CasADi + IPOPT
minimise it (:func:`solve_casadi`); TOPP-RA's reachability analysis on the same
coefficients is the independent cross-check (:func:`solve_toppra`).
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

from mm_fac.timescaling.errors import TimeScalingError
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


def _save_failure(problem: TimeScalingProblem, failure_dir: str | os.PathLike[str] | None
                  ) -> str:
    folder = pathlib.Path(tempfile.gettempdir() if failure_dir is None else failure_dir)
    folder.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(prefix="mm_fac_timescaling_", suffix=".npz", dir=folder)
    os.close(handle)
    problem.save(name)
    return name


def _linear_system(problem: TimeScalingProblem) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Scaled constraints as ``M x + c <= 0`` over ``x`` (dropping constant rows)."""
    a, b, c = problem.scaled()
    n = problem.n_points
    delta = np.diff(problem.gridpoints)
    blocks, offsets, constant_bad = [], [], []
    for i in range(n):
        j0, j1 = (i, i + 1) if i < n - 1 else (i - 1, i)
        d = delta[j0]
        block = np.zeros((a.shape[1], n))
        block[:, j0] += -a[i] / (2 * d)
        block[:, j1] += a[i] / (2 * d)
        block[:, i] += b[i]
        varying = (np.abs(a[i]) > _CONST_ROW) | (np.abs(b[i]) > _CONST_ROW)
        constant_bad += [i] if np.any(c[i][~varying] > 1e-12) else []
        blocks.append(block[varying])
        offsets.append(c[i][varying])
    return np.vstack(blocks), np.concatenate(offsets), constant_bad


def _bounds(problem: TimeScalingProblem) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = np.zeros(problem.n_points), np.full(problem.n_points, X_MAX)
    for idx, value in ((0, problem.x_start), (-1, problem.x_end)):
        if np.isfinite(value):
            lower[idx] = upper[idx] = value
    return lower, upper


def solve_casadi(problem: TimeScalingProblem, failure_dir: str | os.PathLike[str] | None = None,
                 ipopt_options: dict[str, Any] | None = None) -> TimeScalingSolution:
    """Minimise the traversal time over ``x = sd^2`` with IPOPT (convex; module docstring).

    Raises
    ------
    TimeScalingError
        Infeasible or failed solve, or an unbounded problem (``x`` reaching :data:`X_MAX`:
        give a speed limit); the problem is saved to ``failure_dir`` (default: the system's
        temporary folder) and the message names the file.
    """
    import casadi as ca

    matrix, offset, constant_bad = _linear_system(problem)
    if constant_bad:
        raise TimeScalingError(
            f"a speed-independent constraint is violated at grid point(s) {constant_bad} "
            f"(s = {problem.gridpoints[constant_bad[0]]:.4g}): no timing is feasible",
            _save_failure(problem, failure_dir), "infeasible")
    lower, upper = _bounds(problem)
    n = problem.n_points
    x = ca.SX.sym("x", n)
    delta = np.diff(problem.gridpoints)
    root = ca.sqrt(x + _SQRT_EPS)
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
            f"IPOPT failed: {return_status} (max scaled violation {violation:.3g})",
            _save_failure(problem, failure_dir), return_status)
    if np.max(values) > 0.5 * X_MAX:
        raise TimeScalingError(
            "the re-timing is unbounded (sd^2 reached its cap): set a speed limit",
            _save_failure(problem, failure_dir), "unbounded")
    duration = float(traversal_times(problem.gridpoints, values)[-1])
    return TimeScalingSolution(x=values, duration=duration, solver="casadi-ipopt",
                               status=status, solve_seconds=seconds, stats=info)


def _toppra_rows(problem: TimeScalingProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled rows for TOPP-RA, the last grid point's rows moved onto stage ``N - 1``.

    TOPP-RA constrains stages ``0..N-1`` only. The rows of point ``N`` with the arriving
    ``sdd_{N-1}`` are linear in stage ``N - 1``'s ``(u, x)`` since ``x_N = x + 2 Delta u``:
    ``(a_N + 2 Delta b_N) u + b_N x + c_N <= 0``. Other stages get inactive copies
    (``0 u + 0 x - 1 <= 0``), so both solvers see the same discrete problem.
    """
    a, b, c = problem.scaled()
    delta = float(problem.gridpoints[-1] - problem.gridpoints[-2])
    extra_a, extra_b, extra_c = np.zeros_like(a), np.zeros_like(b), -np.ones_like(c)
    extra_a[-2] = a[-1] + 2 * delta * b[-1]
    extra_b[-2] = b[-1]
    extra_c[-2] = c[-1]
    return (np.hstack([a, extra_a]), np.hstack([b, extra_b]), np.hstack([c, extra_c]))


def solve_toppra(problem: TimeScalingProblem,
                 failure_dir: str | os.PathLike[str] | None = None) -> TimeScalingSolution:
    """TOPP-RA (reachability analysis, seidel LP solver) on the same coefficients.

    TOPP-RA needs both end speeds: a free start or end raises :class:`TimeScalingError`; fix
    it first (e.g. to the CasADi optimum with :meth:`TimeScalingProblem.with_ends`). The
    last grid point's rows are imposed as in :func:`solve_casadi` (see :func:`_toppra_rows`).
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
        raise TimeScalingError(f"TOPP-RA failed: {code}", _save_failure(problem, failure_dir),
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
