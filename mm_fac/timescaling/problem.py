r"""Constraint coefficients ``a(s) sdd + b(s) sd^2 + c(s) <= 0`` of a path (eq. 33).

**Constraint form.** Along the path, with ``sd = ds/dt`` and ``sdd = d^2 s/dt^2``, the
unicycle of mm_fac.conventions gives ``v = v_s sd`` with
``v_s = (x' cos heading + y' sin heading) / cos(pitch)``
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

With the ``cwc`` model the rows are the contact wrench cone's facets ``F`` on the required
wrench ``D = D0(sd) + J u`` (:mod:`mm_fac.physics.wrench_cone`), the same form with ``D`` in
place of ``C``; ``N_i >= N_min`` is asked of the cone through ``D - N_min sum_i A n_i`` (every wheel
keeps ``N_min`` along its normal, the rest within its pyramid: sufficient, slightly
conservative). The facet count varies along the path (26 on flat ground, about 80 on curved
ground, for four wheels); samples with fewer facets repeat their last one.
"""

from __future__ import annotations

import os
import pathlib
from dataclasses import dataclass, replace

import numpy as np

from mm_fac.errors import InputError
from mm_fac.physics.contact import ContactModel, compliant_rows, normal_rows
from mm_fac.physics.wrench_cone import cone_facets
from mm_fac.robot.model import Robot
from mm_fac.stability.map import stability_map
from mm_fac.timescaling.path import PathSamples
from mm_fac.world.terrain import Terrain


@dataclass(frozen=True)
class Limits:
    """What the re-timing must respect besides contact and friction (eq. 33).

    ``None`` means no limit. Units: [N], [m/s], [rad/s], [m/s^2], [rad/s^2].
    """

    min_normal: float = 0.0
    """``N_i >= min_normal`` instead of ``N_i >= 0``."""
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
        if not (np.isfinite(self.min_normal) and self.min_normal >= 0):
            raise InputError(f"min_normal must be >= 0 N, got {self.min_normal!r}")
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

    def arriving_controls(self, x: np.ndarray) -> np.ndarray:
        """``sdd`` arriving at each grid point (interval ``i - 1``; the first the leaving one)."""
        sdd = np.diff(x) / (2.0 * np.diff(self.gridpoints))
        return np.concatenate([sdd[:1], sdd])

    def values(self, x: np.ndarray) -> np.ndarray:
        """``max`` of ``a sdd + b x + c`` (N + 1, m) over the leaving and the arriving ``sdd``.

        ``sdd`` is constant on each interval, so each grid point must hold with both of its
        intervals' controls; all entries <= 0 iff ``x = sd^2`` is feasible.
        """
        x = np.asarray(x, dtype=float)
        base = self.b * x[:, None] + self.c
        return np.maximum(self.a * self.controls(x)[:, None],
                          self.a * self.arriving_controls(x)[:, None]) + base

    def check_finite(self) -> None:
        """Raise :class:`InputError` naming the grid points and rows with nan/inf coefficients."""
        bad = ~(np.isfinite(self.a) & np.isfinite(self.b) & np.isfinite(self.c))
        if not np.all(np.isfinite(self.gridpoints)) or np.any(np.diff(self.gridpoints) <= 0):
            raise InputError("the grid points must be finite and strictly increasing")
        if np.any(bad):
            points = np.flatnonzero(bad.any(axis=1))
            k = int(points[0])
            rows = [self.names[j] for j in np.flatnonzero(bad[k])]
            raise InputError(
                f"non-finite constraint coefficients at {points.size} grid point(s), first at "
                f"grid point {k} (s = {self.gridpoints[k]:.6g}), rows {rows[:4]}"
                + (" ..." if len(rows) > 4 else "") + f"; all: {points.tolist()[:20]}")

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


def constraint_coefficients(robot: Robot, terrain: Terrain, samples: PathSamples,
                            contact_model: ContactModel, limits: Limits | None = None
                            ) -> TimeScalingProblem:
    """Coefficients ``a, b, c`` of every constraint at each sample (module docstring).

    Stability rows: :func:`mm_fac.physics.contact.constraint_rows` (with ``friction_scale * rho``)
    applied to the forces ``C`` of two stability maps per sample, at ``sd = 0`` and ``sd = 1``;
    the normal-force rows are shifted by ``min_normal``. Then speed and acceleration limits.
    Ends are free (set them with :meth:`TimeScalingProblem.with_ends`).
    """
    limits = Limits() if limits is None else limits
    n_u = 2 + robot.n_arm
    scaled = replace(contact_model, rho=limits.friction_scale * contact_model.rho)
    if contact_model.name == "cwc":
        a, b, c, names = _cone_rows(robot, terrain, samples, contact_model, scaled.rho,
                                    limits.min_normal)
    else:
        a, b, c, names = _force_rows(robot, terrain, samples, contact_model, scaled,
                                     limits.min_normal)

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
    problem = TimeScalingProblem(gridpoints=samples.s.copy(), a=a, b=b, c=c, names=tuple(names))
    problem.check_finite()
    return problem


def _force_rows(robot: Robot, terrain: Terrain, samples: PathSamples, contact_model: ContactModel,
                scaled: ContactModel, min_normal: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """``a, b, c`` (n, m) of the force rows ``S C <= 0`` and their names.

    Paper, lateral: the pyramid rows; compliant: each pose's rows
    (:func:`~mm_fac.physics.contact.compliant_rows`), padded to the longest.
    """
    n_u = 2 + robot.n_arm
    wheels = robot.wheels
    compliant = contact_model.name == "compliant"
    rows = None if compliant else scaled.force_rows(wheels)
    a_rows, b_rows, c_rows = [], [], []
    for k in range(samples.n):
        still = stability_map(robot, terrain, samples.state(k, 0.0), contact_model)
        moving = stability_map(robot, terrain, samples.state(k, 1.0), contact_model)
        if compliant:  # the rows of each pose (the friction facets of its geometry)
            rows = compliant_rows(still.forces.matrix, scaled.rho, wheels.carries)
        floors = np.where(normal_rows(rows, wheels.n), min_normal, 0.0)
        gain = still.forces.gain
        c0 = still.forces.offset
        c2 = moving.forces.offset - c0
        u_s = samples.velocity[k, :n_u]
        u_ss = samples.accel[k, :n_u]
        a_rows.append(rows @ (gain @ u_s))
        b_rows.append(rows @ (c2 + gain @ u_ss))
        c_rows.append(rows @ c0 + floors)
    if not compliant:
        names = list(scaled.row_names(wheels, normal_floor="N_min"))
        return np.array(a_rows), np.array(b_rows), np.array(c_rows), names
    width = max(len(r) for r in a_rows)
    names = [f"{w}: N >= N_min" for w in wheels.names] + [
        f"friction facet {j}" for j in range(width - wheels.n)]
    return _padded(a_rows, width), _padded(b_rows, width), _padded(c_rows, width), names


def _padded(rows: list[np.ndarray], width: int) -> np.ndarray:
    """Rows of different lengths as one array, each padded with copies of its last entry."""
    return np.array([np.concatenate([r, np.repeat(r[-1:], width - len(r))]) for r in rows])


def _cone_rows(robot: Robot, terrain: Terrain, samples: PathSamples, contact_model: ContactModel,
               rho: float, min_normal: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """``a, b, c`` (n, m) of the cone's facet rows ``F D <= 0`` and their names (cwc)."""
    n_u = 2 + robot.n_arm
    lateral = replace(contact_model, name="lateral")  # the same A and D, without facets
    wheels = robot.wheels
    n = wheels.n
    a_rows, b_rows, c_rows = [], [], []
    for k in range(samples.n):
        still = stability_map(robot, terrain, samples.state(k, 0.0), lateral)
        moving = stability_map(robot, terrain, samples.state(k, 1.0), lateral)
        matrix = still.forces.matrix
        facets = cone_facets(matrix, rho, wheels.carries)
        kept = matrix[:, n:2 * n].sum(axis=1) * min_normal  # N_min along every normal
        gain = still.wrench.gain
        d0 = still.wrench.offset
        d2 = moving.wrench.offset - d0
        a_rows.append(facets @ (gain @ samples.velocity[k, :n_u]))
        b_rows.append(facets @ (d2 + gain @ samples.accel[k, :n_u]))
        c_rows.append(facets @ (d0 - kept))
    width = max(len(r) for r in a_rows)
    names = [f"wrench cone facet {j}" for j in range(width)]
    return _padded(a_rows, width), _padded(b_rows, width), _padded(c_rows, width), names
