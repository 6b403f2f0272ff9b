r"""Time-optimal re-timing of a planned path under the stability constraints (paper ref. [21]).

The greedy planner fixes the speeds step by step. This module keeps its path and finds the
fastest timing of it that keeps every wheel in contact and within its friction limit (eq. 33),
the arm following its planned joint path.

**Path.** The planned states are interpolated by cubic splines in a path parameter ``s``
(:class:`PathSpline`): ``(x, y, heading, arm angles)(s)``, the posture following from the
terrain. ``s`` is the cumulative generalised arc length of the planned states (default;
``ds^2 = dx^2 + dy^2 + l^2 (dheading^2 + |dphi|^2)``) or the planned time.

**Constraint form.** Along the path, with ``sd = ds/dt`` and ``sdd = d^2 s/dt^2``, DESIGN's
unicycle gives ``v = v_s sd`` with ``v_s = (x' cos heading + y' sin heading) / cos(pitch)``
(the path's speed along the chassis forward axis per unit ``s``) and

.. math::

    \dot v = v_s\,\ddot s + v_s'\,\dot s^2, \quad
    \ddot{\mathrm{heading}} = \mathrm{heading}'\,\ddot s + \mathrm{heading}''\,\dot s^2, \quad
    \ddot\phi = \phi'\,\ddot s + \phi''\,\dot s^2,

with ``v_s' = (w' + v_s \sin(pitch) pitch') / cos(pitch)``, ``w = v_s cos(pitch)`` and
``pitch'`` from the exact posture derivatives. For a fixed state the wheel forces are
``C = c0(sd) + K u`` with ``K`` independent of the velocities and ``c0`` a constant (gravity)
plus a form homogeneous quadratic in the velocities (centripetal, Coriolis, terrain
curvature), all proportional to ``sd``. Hence every stability row ``S C <= 0`` (eq. 33) is

.. math:: a(s)\,\ddot s + b(s)\,\dot s^2 + c(s) \le 0,

``a = S K u_s``, ``b = S (c0(1) - c0(0) + K u_ss)``, ``c = S c0(0)``: two stability maps per
grid point (``sd = 0`` and ``sd = 1``) give it exactly. Speed and acceleration limits have
the same form.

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
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from mm_fac import contact, posture
from mm_fac.errors import InputError, MmFacError
from mm_fac.fac import AccelerationGrid
from mm_fac.measures import Settings, default_grid, record_trajectory
from mm_fac.robot import Robot, load_base, load_robot
from mm_fac.state import State
from mm_fac.terrain import Terrain, parse_terrain
from mm_fac.trajectory import Trajectory

PARAMETERS = ("arclength", "time")
BOUNDARY = ("original", "rest", "free")
X_MAX = 1e6
"""Upper bound on ``sd^2``; an optimum reaching it means the problem is unbounded."""
_SQRT_EPS = 1e-12  # regularises sqrt(x) at x = 0 in IPOPT's objective
_CONST_ROW = 1e-12  # a normalised row with |a|, |b| below this is a constant


class TimeScalingError(MmFacError):
    """A time-scaling solve failed; the problem is saved as ``.npz`` at :attr:`problem_path`."""

    def __init__(self, message: str, problem_path: str | None = None,
                 status: str | None = None):
        self.problem_path, self.status = problem_path, status
        where = f" (problem saved to {problem_path})" if problem_path else ""
        super().__init__(message + where)


# ------------------------------------------------------------------------------------------
# path


@dataclass(frozen=True)
class PathSamples:
    """The path and its ``s``-derivatives at grid points ``s`` (all arrays have ``n`` rows).

    Attributes
    ----------
    s : (n,) path parameter [m or s]
    x, y, heading : (n,) [m, m, rad]
    arm : (n, n_arm) arm angles [rad]
    velocity : (n, 2 + n_arm)
        ``(v_s, heading', phi')``: the state's ``(v, heading_rate, arm_rates) = velocity * sd``.
    accel : (n, 2 + n_arm)
        ``(v_s', heading'', phi'')``: the controls are ``u = velocity * sdd + accel * sd^2``.
    slip : (n,)
        ``|lateral part of (x', y')| / max_n |(x', y')|``: how far the spline departs from
        the non-holonomic unicycle (0 for an exact unicycle path).
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    arm: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray
    slip: np.ndarray

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.s.shape[0])

    def state(self, k: int, sd: float) -> State:
        """State at sample ``k`` moving along the path at ``sd`` [1/s]."""
        vel = self.velocity[k] * sd
        return State(self.x[k], self.y[k], self.heading[k], vel[0], vel[1],
                     arm_angles=self.arm[k], arm_rates=vel[2:])

    def control(self, k: int, sd: float, sdd: float, n_u: int) -> np.ndarray:
        """``u = (vdot, heading_accel, arm accels)[:n_u]`` at sample ``k`` for ``(sd, sdd)``."""
        return (self.velocity[k] * sdd + self.accel[k] * sd**2)[:n_u]


@dataclass(frozen=True)
class PathSpline:
    """Cubic splines through the planned states as functions of the path parameter ``s``.

    Attributes
    ----------
    knots : (K,) ``s`` at the planned states kept (repeated states dropped)
    state_index : (K,) index of each knot's planned state
    parameter : ``"arclength"`` [m] or ``"time"`` [s]
    spline : CubicSpline of ``(x, y, heading unwrapped, arm angles...)``
    n_arm : number of arm joints
    """

    knots: np.ndarray
    state_index: np.ndarray
    parameter: str
    spline: CubicSpline
    n_arm: int

    @property
    def length(self) -> float:
        """``s`` at the path's end (starts at 0)."""
        return float(self.knots[-1])

    def sample(self, terrain: Terrain, wheel_offsets: np.ndarray,
               s: np.ndarray) -> PathSamples:
        """Path values and derivatives at ``s``, with ``v_s, v_s'`` from the exact posture."""
        s = np.asarray(s, dtype=float)
        q, dq, ddq = (self.spline(s, nu) for nu in (0, 1, 2))
        x, y, heading = q[:, 0], q[:, 1], q[:, 2]
        xs, ys, hs = dq[:, 0], dq[:, 1], dq[:, 2]
        xss, yss, hss = ddq[:, 0], ddq[:, 1], ddq[:, 2]
        ch, sh = np.cos(heading), np.sin(heading)
        w = xs * ch + ys * sh  # horizontal speed along the heading, per unit s
        lateral = -xs * sh + ys * ch
        w_s = xss * ch + yss * sh + hs * lateral
        derivs = posture.derivatives(terrain, wheel_offsets, x, y, heading)
        pitch = derivs.value[:, 2]
        cp, sp = np.cos(pitch), np.sin(pitch)
        # pitch' with the unicycle's horizontal velocity (what kinematics.base_motion uses)
        p_s = np.stack([w * ch, w * sh, hs], axis=1)
        pitch_s = np.einsum("na,na->n", derivs.jacobian[:, 2, :], p_s)
        v_s = w / cp
        v_ss = (w_s + v_s * sp * pitch_s) / cp
        velocity = np.column_stack([v_s, hs, dq[:, 3:]])
        accel = np.column_stack([v_ss, hss, ddq[:, 3:]])
        slip = np.abs(lateral) / max(float(np.max(np.hypot(xs, ys))), 1e-12)
        return PathSamples(s=s, x=x, y=y, heading=heading, arm=q[:, 3:], velocity=velocity,
                           accel=accel, slip=slip)


def path_from_trajectory(trajectory: Trajectory, parameter: str = "arclength",
                         angle_length: float = 0.5) -> PathSpline:
    """Splines through ``trajectory``'s states (section "Path" of the module docstring).

    Parameters
    ----------
    trajectory : Trajectory
        The planned states.
    parameter : str
        ``"arclength"``: ``s`` = cumulative generalised arc length [m]; ``"time"``: ``s`` = the
        planned time from its start [s] (``sd = 1`` is then the planned timing).
    angle_length : float
        Length [m] weighting heading and arm angle changes in the arc length.
    """
    if parameter not in PARAMETERS:
        raise InputError(f"parameter must be one of {PARAMETERS}, got {parameter!r}")
    if not angle_length > 0:
        raise InputError(f"angle_length must be > 0 m, got {angle_length!r}")
    if trajectory.n_states < 2:
        raise InputError(f"a path needs >= 2 states, the trajectory has {trajectory.n_states}")
    heading = np.unwrap(trajectory.heading)
    values = np.column_stack([trajectory.x, trajectory.y, heading, trajectory.arm_angles])
    if parameter == "time":
        steps = np.diff(trajectory.time)
    else:
        d = np.diff(values, axis=0)
        steps = np.sqrt(d[:, 0]**2 + d[:, 1]**2
                        + angle_length**2 * np.sum(d[:, 2:]**2, axis=1))
    keep = np.concatenate([[True], steps > 1e-9])
    knots = np.concatenate([[0.0], np.cumsum(steps)])[keep]
    if knots.size < 2:
        raise InputError("the trajectory does not move: all its states coincide")
    index = np.flatnonzero(keep)
    spline = CubicSpline(knots, values[index], axis=0, bc_type="not-a-knot")
    return PathSpline(knots=knots, state_index=index, parameter=parameter, spline=spline,
                      n_arm=trajectory.arm_angles.shape[1])


# ------------------------------------------------------------------------------------------
# constraints


@dataclass(frozen=True)
class Limits:
    """What the re-timing must respect besides contact and friction (eq. 33).

    ``None`` means no limit. Units: [N], [m/s], [rad/s], [m/s^2], [rad/s^2].
    """

    margin_normal: float = 0.0
    """``N_i >= margin_normal`` instead of ``N_i >= 0``."""
    friction_scale: float = 1.0
    """Friction coefficient used: ``friction_scale * rho`` (in (0, 1])."""
    max_speed: float | None = None
    max_heading_rate: float | None = None
    arm_velocity: tuple[float, ...] | None = None
    """Per-joint rate limits; ``None``: the robot's URDF limits (``robot.arm_velocity_limit``)."""
    max_vdot: float | None = None
    max_heading_accel: float | None = None
    max_arm_accel: float | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.margin_normal) and self.margin_normal >= 0):
            raise InputError(f"margin_normal must be >= 0 N, got {self.margin_normal!r}")
        if not (0 < self.friction_scale <= 1):
            raise InputError(f"friction_scale must be in (0, 1], got {self.friction_scale!r}")
        for name in ("max_speed", "max_heading_rate", "max_vdot", "max_heading_accel",
                     "max_arm_accel"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise InputError(f"{name} must be > 0 (or None), got {value!r}")


@dataclass(frozen=True)
class TimeScalingProblem:
    """``a sdd + b sd^2 + c <= 0`` at grid points ``s_0..s_N`` (rows named in ``names``).

    Attributes
    ----------
    gridpoints : (N + 1,) ``s`` at the grid points
    a, b, c : (N + 1, m) coefficients, each row in its physical unit ([N] for forces)
    names : (m,) what each row limits
    x_start, x_end : ``sd^2`` at the ends, or ``nan`` for free
    """

    gridpoints: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    names: tuple[str, ...]
    x_start: float = float("nan")
    x_end: float = float("nan")

    @property
    def n_points(self) -> int:
        """Number of grid points ``N + 1``."""
        return int(self.gridpoints.shape[0])

    def controls(self, x: np.ndarray) -> np.ndarray:
        """``sdd`` at each grid point (interval ``i``; the last point the arriving one)."""
        sdd = np.diff(x) / (2.0 * np.diff(self.gridpoints))
        return np.concatenate([sdd, sdd[-1:]])

    def values(self, x: np.ndarray) -> np.ndarray:
        """``a sdd + b x + c`` (N + 1, m): all <= 0 iff ``x = sd^2`` is feasible."""
        x = np.asarray(x, dtype=float)
        return self.a * self.controls(x)[:, None] + self.b * x[:, None] + self.c

    def scaled(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``a, b, c`` with each row divided by ``max(|a|, |b|, |c|)`` (same feasible set)."""
        scale = np.maximum(np.maximum(np.abs(self.a), np.abs(self.b)), np.abs(self.c))
        scale = np.where(scale > 0, scale, 1.0)
        return self.a / scale, self.b / scale, self.c / scale

    def save(self, path: str | os.PathLike[str]) -> pathlib.Path:
        """Write the problem to ``.npz`` (reload with :meth:`load`)."""
        target = pathlib.Path(path)
        np.savez(target, gridpoints=self.gridpoints, a=self.a, b=self.b, c=self.c,
                 names=np.array(self.names), x_start=self.x_start, x_end=self.x_end)
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TimeScalingProblem:
        """Read a problem written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            return cls(gridpoints=data["gridpoints"], a=data["a"], b=data["b"], c=data["c"],
                       names=tuple(str(n) for n in data["names"]),
                       x_start=float(data["x_start"]), x_end=float(data["x_end"]))

    def with_ends(self, x_start: float, x_end: float) -> TimeScalingProblem:
        """The same problem with other end conditions (``nan`` = free)."""
        return TimeScalingProblem(self.gridpoints, self.a, self.b, self.c, self.names,
                                  float(x_start), float(x_end))


def lock_arm(samples: PathSamples, tolerance: float = 1e-9) -> PathSamples:
    """``samples`` with the arm at rest (``arm_mode="locked"``); the path must not move it."""
    moving = samples.velocity[:, 2:]
    if moving.size and np.max(np.abs(moving)) > tolerance:
        raise InputError("arm_mode 'locked' needs a fixed arm, but the path moves the arm "
                         f"(max |phi'| = {np.max(np.abs(moving)):.3g})")
    velocity, accel = samples.velocity.copy(), samples.accel.copy()
    velocity[:, 2:] = 0.0
    accel[:, 2:] = 0.0
    return replace(samples, velocity=velocity, accel=accel)


def stability_row_names(model: str, wheel_names: Sequence[str]) -> list[str]:
    """Names of the rows of :func:`mm_fac.contact.constraint_rows`, in its order."""
    names = []
    for wheel in wheel_names:
        names.append(f"{wheel}: N >= N_min")
        if model == "paper":
            names += [f"{wheel}: +T <= rho N", f"{wheel}: -T <= rho N"]
        else:
            names += [f"{wheel}: {st}T {sl}L <= rho N" for st in "+-" for sl in "+-"]
    return names


def constraint_coefficients(robot: Robot, terrain: Terrain, samples: PathSamples,
                            settings: Settings, limits: Limits | None = None
                            ) -> TimeScalingProblem:
    """Coefficients ``a, b, c`` of every constraint at each sample (module docstring).

    Stability rows: :func:`mm_fac.contact.constraint_rows` (with ``friction_scale * rho``)
    applied to the forces ``C`` of two stability maps per sample, at ``sd = 0`` and ``sd = 1``;
    the normal-force rows are shifted by ``margin_normal``. Then speed and acceleration limits.
    Ends are free (set them with :meth:`TimeScalingProblem.with_ends`).
    """
    limits = Limits() if limits is None else limits
    n_u = 2 + robot.n_arm if (settings.arm_mode == "free" and robot.has_arm) else 2
    if n_u == 2:
        samples = lock_arm(samples)
    rows = contact.constraint_rows(settings.contact_model, limits.friction_scale * settings.rho)
    normal_rows = np.any(rows[:, 4:8] == -1.0, axis=1) & (np.count_nonzero(rows, axis=1) == 1)
    names = stability_row_names(settings.contact_model, robot.wheel_names)
    a_rows, b_rows, c_rows = [], [], []
    for k in range(samples.n):
        still = settings.map(robot, terrain, samples.state(k, 0.0))
        moving = settings.map(robot, terrain, samples.state(k, 1.0))
        gain = still.forces.gain
        c0 = still.forces.offset
        c2 = moving.forces.offset - c0
        u_s = samples.velocity[k, :n_u]
        u_ss = samples.accel[k, :n_u]
        a_rows.append(rows @ (gain @ u_s))
        b_rows.append(rows @ (c2 + gain @ u_ss))
        c_rows.append(rows @ c0 + np.where(normal_rows, limits.margin_normal, 0.0))
    a, b, c = np.array(a_rows), np.array(b_rows), np.array(c_rows)

    extra_a, extra_b, extra_c = [], [], []

    def rate_limit(name: str, column: np.ndarray, limit: float | None) -> None:
        if limit is None or not np.isfinite(limit):
            return
        names.append(name)
        extra_a.append(np.zeros(samples.n))
        extra_b.append(column**2)
        extra_c.append(np.full(samples.n, -float(limit)**2))

    def accel_limit(name: str, j: int, limit: float | None) -> None:
        if limit is None:
            return
        for sign in (1.0, -1.0):
            names.append(f"{'+' if sign > 0 else '-'}{name}")
            extra_a.append(sign * samples.velocity[:, j])
            extra_b.append(sign * samples.accel[:, j])
            extra_c.append(np.full(samples.n, -float(limit)))

    rate_limit("speed", samples.velocity[:, 0], limits.max_speed)
    rate_limit("heading_rate", samples.velocity[:, 1], limits.max_heading_rate)
    accel_limit("vdot", 0, limits.max_vdot)
    accel_limit("heading_accel", 1, limits.max_heading_accel)
    if n_u > 2:
        arm_limits = (robot.arm_velocity_limit if limits.arm_velocity is None
                      else np.broadcast_to(np.asarray(limits.arm_velocity, float), (robot.n_arm,)))
        for j in range(robot.n_arm):
            limit = float(arm_limits[j])
            rate_limit(f"{robot.arm_joint_names[j]} rate", samples.velocity[:, 2 + j],
                       limit if limit > 0 else None)
            accel_limit(f"{robot.arm_joint_names[j]} accel", 2 + j, limits.max_arm_accel)
    if extra_a:
        a = np.column_stack([a, *extra_a])
        b = np.column_stack([b, *extra_b])
        c = np.column_stack([c, *extra_c])
    return TimeScalingProblem(gridpoints=samples.s.copy(), a=a, b=b, c=c, names=tuple(names))


# ------------------------------------------------------------------------------------------
# solutions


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


# ------------------------------------------------------------------------------------------
# re-timing a trajectory


def robot_from_metadata(metadata: dict[str, Any]) -> Robot:
    """The robot a trajectory was planned with, from its metadata.

    ``metadata["arm"]`` (an arm name for :func:`mm_fac.robot.load_robot`) if present; else
    ``n_arm == 0`` -> :func:`~mm_fac.robot.load_base`, ``n_arm == 2`` with ``"paper_arm"`` in
    ``metadata["robot"]`` -> ``load_robot("paper")``.
    """
    if "arm" in metadata:
        return load_robot(metadata["arm"])
    name, n_arm = str(metadata.get("robot", "")), metadata.get("n_arm")
    if n_arm == 0:
        return load_base()
    if n_arm == 2 and "paper_arm" in name:
        return load_robot("paper")
    raise InputError(f"cannot rebuild robot {name!r} (n_arm={n_arm!r}) from the trajectory's "
                     "metadata; pass the robot, or store metadata['arm']")


def _arm_name(metadata: dict[str, Any], robot: Robot) -> str | None:
    if "arm" in metadata:
        return str(metadata["arm"])
    if not robot.has_arm:
        return "none"
    return "paper" if "paper_arm" in robot.name and robot.n_arm == 2 else None


def settings_from_metadata(metadata: dict[str, Any]) -> Settings:
    """:class:`~mm_fac.measures.Settings` recorded in the metadata (defaults if absent)."""
    given = metadata.get("settings") or {}
    allowed = {"contact_model", "rho", "rcond", "arm_mode"}
    return Settings(**{k: v for k, v in given.items() if k in allowed})


def _grid_from_metadata(metadata: dict[str, Any], robot: Robot, settings: Settings
                        ) -> AccelerationGrid:
    spec = metadata.get("grid")
    if spec:
        return AccelerationGrid(lower=tuple(spec["lower"]), upper=tuple(spec["upper"]),
                                points=tuple(spec["points"]), names=tuple(spec["names"]))
    return default_grid(robot, settings.arm_mode)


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

    def tightest(self) -> dict[str, Any]:
        """The constraint that binds at most grid points, and where.

        Returns ``name``, ``count`` (grid points where it is the tightest row), ``s_first``,
        ``s_last``, ``fraction`` of the grid, ``s_min_slack`` (where its scaled slack is least).
        """
        a, b, c = self.problem.scaled()
        sdd = self.problem.controls(self.solution.x)
        values = a * sdd[:, None] + b * self.solution.x[:, None] + c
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
    if option == "original":
        return max(planned_sd, 0.0) ** 2
    if option == "rest":
        return 0.0
    if option == "free":
        return float("nan")
    raise InputError(f"{which} must be one of {BOUNDARY} or a path speed sd >= 0, got {option!r}")


def retime(
    trajectory: Trajectory, robot: Robot | None = None, terrain: Terrain | None = None, *,
    n_grid: int = 100, parameter: str = "arclength", limits: Limits | None = None,
    start: str | float = "original", end: str | float = "original", check: str | None = None,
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
    n_grid : int
        Grid points along ``s`` (>= 3).
    parameter : str
        Path parameter, ``"arclength"`` or ``"time"`` (:func:`path_from_trajectory`).
    limits : Limits, optional
        Margins, friction scale, speed and acceleration limits.
    start, end : str or float
        ``"original"`` (the planned speed there), ``"rest"``, ``"free"``, or a path speed ``sd``.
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
    if not (isinstance(n_grid, int) and n_grid >= 3):
        raise InputError(f"n_grid must be an integer >= 3, got {n_grid!r}")
    if check not in (None, "toppra"):
        raise InputError(f"check must be None or 'toppra', got {check!r}")
    meta = trajectory.metadata
    robot = robot_from_metadata(meta) if robot is None else robot
    if terrain is None:
        if not meta.get("terrain"):
            raise InputError("the trajectory's metadata has no terrain spec; pass the terrain")
        terrain = parse_terrain(meta["terrain"])
    settings = settings_from_metadata(meta)
    if trajectory.arm_angles.shape[1] != robot.n_arm:
        raise InputError(f"trajectory has {trajectory.arm_angles.shape[1]} arm joints but "
                         f"robot {robot.name!r} has {robot.n_arm}")
    limits = Limits() if limits is None else limits
    path = path_from_trajectory(trajectory, parameter)
    grid_s = np.linspace(0.0, path.length, n_grid)
    samples = path.sample(terrain, robot.wheel_offsets, grid_s)
    if not (settings.arm_mode == "free" and robot.has_arm):
        samples = lock_arm(samples)
    at_knots = path.sample(terrain, robot.wheel_offsets, path.knots)
    planned_sd = planned_path_speed(trajectory, path, at_knots)
    problem = constraint_coefficients(robot, terrain, samples, settings, limits).with_ends(
        _boundary_x("start", start, planned_sd[0]), _boundary_x("end", end, planned_sd[-1]))
    solution = solve_casadi(problem, failure_dir)
    checked = None
    if check == "toppra":
        checked = solve_toppra(problem.with_ends(solution.x[0], solution.x[-1]), failure_dir)
        ratio = solution.duration / checked.duration
        if abs(ratio - 1.0) > check_tolerance:
            raise TimeScalingError(
                f"CasADi ({solution.duration:.6g} s) and TOPP-RA ({checked.duration:.6g} s) "
                f"durations differ by {100 * abs(ratio - 1):.3g} % (> {100 * check_tolerance}"
                " %)", _save_failure(problem, failure_dir), "check-failed")

    n_u = 2 + robot.n_arm if (settings.arm_mode == "free" and robot.has_arm) else 2
    sd, sdd = solution.sd, problem.controls(solution.x)
    controls = np.array([samples.control(k, sd[k], sdd[k], n_u) for k in range(n_grid)])
    states = [samples.state(k, sd[k]) for k in range(n_grid)]
    times = traversal_times(grid_s, solution.x) + float(trajectory.time[0])
    recorded = controls.copy()
    recorded[-1] = 0.0
    info = {
        "status": solution.status,
        "solver": {"name": solution.solver, "solve_seconds": solution.solve_seconds,
                   **solution.stats},
        "retimed_from": {"duration": trajectory.duration, "status": trajectory.status,
                         "planner": meta.get("planner"), "file": source},
        "timescaling": {"n_grid": n_grid, "parameter": parameter, "limits": asdict(limits),
                        "start": start, "end": end, "duration": solution.duration,
                        "max_slip": float(np.max(samples.slip)),
                        "toppra_duration": None if checked is None else checked.duration},
    }
    arm = _arm_name(meta, robot)
    if arm is not None:
        info["arm"] = arm
    for key in ("planner", "scenario", "seed"):
        if key in meta:
            info[key] = meta[key]
    retimed = record_trajectory(robot, terrain, states, recorded, times,
                                _grid_from_metadata(meta, robot, settings), settings,
                                metadata=info)
    return RetimeResult(trajectory=retimed, original_duration=trajectory.duration,
                        problem=problem, solution=solution, toppra=checked, samples=samples,
                        controls=controls, planned_s=path.knots, planned_sd=planned_sd)
