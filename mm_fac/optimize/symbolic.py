r"""One state's physics as CasADi expressions: terrain, posture, kinematics, ``A`` and ``D``.

The same chain as :func:`mm_fac.stability_map` (see mm_fac.conventions), written a second,
independent way so that CasADi can differentiate it inside the trajectory optimisation:

- **terrain** ``g(x, y)``: :class:`~mm_fac.world.terrain.Plane` and
  :class:`~mm_fac.world.terrain.Sinusoid` analytically (an
  :class:`~mm_fac.world.elevation_map.ElevationMap` is refused, :func:`terrain_height`);
- **posture** (eq. 3, the project's exact posture): ``q = (z, roll, pitch)`` is not solved
  here but kept as a decision variable with the optimality condition
  ``F(q, p) = d/dq (1/2 sum_i gap_i^2) = 0`` (:func:`posture_residual`) as an equality
  constraint, ``p = (x, y, heading)``. The ``n`` contacts and gaps are
  :func:`mm_fac.motion.posture.contact_expressions` on the analytic terrain (point contacts
  or rims, whose contact follows the terrain's normal there). Its rates follow from
  differentiating ``F = 0`` along the motion (the implicit function theorem, as in
  :mod:`mm_fac.motion.posture`):
  ``q_dot = -F_q^{-1} F_p p_dot`` and
  ``q_ddot = -F_q^{-1} (F_p p_ddot + w_dot^T (d^2 F / dw^2) w_dot)``, ``w = (q, p)``;
- **base kinematics** (eq. 16, 34): the unicycle ``(x, y)' = v cos(pitch) (cos, sin)(heading)``;
- **required wrench** ``D`` (eq. 19-28, 37-38): the Newton-Euler wrench of every body of the
  robot's Pinocchio model (chassis and arm links), summed at the chassis CoM in W,
  ``D = sum_b [m_b (a_b - g); (c_b - p) x m_b (a_b - g) + I_b w_dot_b + w_b x I_b w_b]``.
  That is the free-flyer part of RNEA (the rate of change of the robot's momentum minus
  gravity), here from each body's forward kinematics differentiated twice by CasADi
  instead of Pinocchio's recursion: an independent path to
  :func:`mm_fac.physics.dynamics.required_wrench`;
- **contact matrix** ``A`` (eq. 17-28, the lateral/cwc model): columns ``[f; r x f]`` for the
  traction ``t_i``, normal ``n_i`` and side ``l_i = n_i x t_i`` directions, in ``C`` order
  ``[T_1..T_n, N_1..N_n, L_1..L_n]``; a direction a contact does not carry is a zero column
  (:func:`mm_fac.physics.contact.contact_matrix`).

State vector ``X = (x, y, heading, v, heading_rate, arm angles, arm rates)`` [m, m, rad,
m/s, rad/s, rad, rad/s], control ``u = (vdot, heading_accel, arm accels)`` [m/s^2, rad/s^2,
rad/s^2], as in :mod:`mm_fac.motion.evolution`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from mm_fac.conventions import GRAVITY
from mm_fac.errors import InputError
from mm_fac.motion.posture import contact_expressions
from mm_fac.robot.model import Robot
from mm_fac.robot.wheels import Wheels
from mm_fac.world.terrain import Plane, Sinusoid, Terrain

HeightFunction = Callable[[ca.SX, ca.SX], ca.SX]


def terrain_height(terrain: Terrain) -> HeightFunction:
    """``g(x, y)`` [m] of ``terrain`` as a CasADi expression builder.

    Raises
    ------
    InputError
        For terrains other than :class:`Plane` and :class:`Sinusoid` (an elevation map's
        quintic spline is not written in CasADi yet).
    """
    if isinstance(terrain, Plane):
        slope_x = float(np.tan(terrain.slope) * np.cos(terrain.direction))
        slope_y = float(np.tan(terrain.slope) * np.sin(terrain.direction))
        height0 = float(terrain.height0)
        return lambda x, y: height0 + slope_x * x + slope_y * y
    if isinstance(terrain, Sinusoid):
        amp_a, wave_a, amp_b, wave_b = terrain.A, terrain.a, terrain.B, terrain.b
        return lambda x, y: amp_a * ca.sin(wave_a * x) + amp_b * ca.cos(wave_b * y)
    raise InputError(
        f"trajectory optimisation supports plane and sinusoid terrains, not "
        f"{type(terrain).__name__}: an elevation map's spline is not written in CasADi yet")


def rotation(heading: ca.SX, roll: ca.SX, pitch: ca.SX) -> ca.SX:
    """``R = Rz(heading) Ry(pitch) Rx(roll)`` (B -> W), as ``posture.rotation_matrix``.

    The CasADi twin of :func:`mm_fac.motion.posture.rotation_matrix`.
    """
    ch, sh, cp, sp = ca.cos(heading), ca.sin(heading), ca.cos(pitch), ca.sin(pitch)
    cr, sr = ca.cos(roll), ca.sin(roll)
    return ca.vertcat(
        ca.horzcat(ch * cp, ch * sp * sr - sh * cr, ch * sp * cr + sh * sr),
        ca.horzcat(sh * cp, sh * sp * sr + ch * cr, sh * sp * cr - ch * sr),
        ca.horzcat(-sp, cp * sr, cp * cr))


def _axis_rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues' rotation by ``angle`` [rad] about the unit ``axis``."""
    k = axis / np.linalg.norm(axis)
    skew = ca.DM([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return ca.DM.eye(3) + ca.sin(angle) * skew + (1 - ca.cos(angle)) * (skew @ skew)


def _slope_function(height_fn: HeightFunction) -> ca.Function:
    """``(x, y) -> (g_x, g_y)`` of ``height_fn``."""
    sx, sy = ca.SX.sym("sx"), ca.SX.sym("sy")
    return ca.Function("slope", [sx, sy], [ca.gradient(height_fn(sx, sy), ca.vertcat(sx, sy))])


def contact_points(height_fn: HeightFunction, wheels: Wheels, q: ca.SX, p: ca.SX
                   ) -> tuple[ca.SX, ca.SX]:
    """Contact points (n x 3) and wheel gaps ``c_iz - g(c_ix, c_iy)`` (n) (eq. 3).

    :func:`mm_fac.motion.posture.contact_expressions` with the terrain ``height_fn``: point
    contacts ``c_i = p + R h_i``, rims at the fixed point ``c = h_W - r d(n(c))``.
    """
    slope = _slope_function(height_fn)

    def wheel_slope(x: ca.SX, y: ca.SX) -> tuple[ca.SX, ca.SX]:
        g_xy = slope(x, y)
        return g_xy[0], g_xy[1]

    return contact_expressions(ca.vertcat(p[0], p[1], q[0]), rotation(p[2], q[1], q[2]),
                               ca.DM(wheels.hubs), ca.DM(wheels.radii), ca.DM(wheels.axes),
                               wheels.shapes, lambda _: height_fn, lambda _: wheel_slope)


def posture_residual(height_fn: HeightFunction, wheels: Wheels, q: ca.SX, p: ca.SX
                     ) -> ca.SX:
    """``F(q, p) = d/dq (1/2 sum_i gap_i^2)`` (3): zero at the exact posture (eq. 3)."""
    gaps = contact_points(height_fn, wheels, q, p)[1]
    return ca.gradient(0.5 * ca.dot(gaps, gaps), q)


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                      a[0] * b[1] - a[1] * b[0])


def _time_derivative(expr: ca.SX, coords: ca.SX, rates: ca.SX) -> ca.SX:
    """``d expr / dt = (d expr / d coords) rates`` for an expression of ``coords`` only."""
    return ca.jtimes(expr, coords, rates)


@dataclass(frozen=True)
class SymbolicModel:
    """CasADi functions of one robot on one terrain (module docstring).

    Attributes
    ----------
    n_arm : int
        Free arm joints; ``n_x = 5 + 2 n_arm`` states, ``n_u = 2 + n_arm`` controls.
    residual : casadi.Function
        ``(q (3), p (3)) -> F (3)``: the posture condition (eq. 3).
    generalised : casadi.Function
        ``(X, q, u) -> (theta, theta_dot, theta_ddot)``: the coordinates
        ``(x, y, z, heading, roll, pitch, arm angles)`` and their first and second time
        derivatives (eq. 16, 34 and the implicit posture rates).
    wrench : casadi.Function
        ``(theta, theta_dot, theta_ddot) -> D (6)``: required wrench at the chassis CoM in W
        [N, N m] (eq. 19-28, 37-38).
    matrix : casadi.Function
        ``(X, q) -> A (6 x 3n)``: the contact matrix (eq. 28, lateral/cwc columns).
    knot : casadi.Function
        ``(X, q, u) -> (F (3), A (6 x 3n), D (6))``: all of the above at one state.
    """

    n_arm: int
    residual: ca.Function
    generalised: ca.Function
    wrench: ca.Function
    matrix: ca.Function
    knot: ca.Function

    @property
    def n_x(self) -> int:
        """Length of the state vector."""
        return 5 + 2 * self.n_arm

    @property
    def n_u(self) -> int:
        """Length of the control vector."""
        return 2 + self.n_arm


def _joint_motion(robot: Robot, joint_id: int, angle: ca.SX) -> ca.SX:
    """Rotation of one revolute joint of ``robot.model`` by ``angle`` [rad]."""
    joint = robot.model.joints[joint_id]
    kind = joint.shortname()
    axes = {"JointModelRX": [1.0, 0, 0], "JointModelRY": [0, 1.0, 0],
            "JointModelRZ": [0, 0, 1.0]}
    if kind in axes:
        return _axis_rotation(np.array(axes[kind]), angle)
    if kind == "JointModelRevoluteUnaligned":
        return _axis_rotation(np.asarray(joint.extract().axis, dtype=float), angle)
    raise InputError(f"trajectory optimisation handles revolute arm joints only; joint "
                     f"{robot.model.names[joint_id]!r} is {kind}")


def _multibody_wrench(robot: Robot, theta: ca.SX, theta_dot: ca.SX, theta_ddot: ca.SX
                      ) -> ca.SX:
    """``D`` (6) from every body's Newton-Euler wrench (module docstring)."""
    model = robot.model
    q_numeric = robot.configuration(None)
    free_index = {int(i): 6 + k for k, i in enumerate(robot.arm_q_indices())}
    base_position = theta[0:3]
    base_rotation = rotation(theta[3], theta[4], theta[5])
    placements: dict[int, tuple[ca.SX, ca.SX]] = {}
    gravity = ca.DM(GRAVITY)
    total = ca.SX.zeros(6)
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        local = model.jointPlacements[joint_id]
        if joint.shortname() == "JointModelFreeFlyer":
            if model.parents[joint_id] != 0:
                raise InputError("the free flyer must be the root joint")
            rot = base_rotation @ ca.DM(local.rotation)
            pos = base_position + base_rotation @ ca.DM(local.translation)
        else:
            parent_rot, parent_pos = placements[model.parents[joint_id]]
            idx = joint.idx_q
            angle = theta[free_index[idx]] if idx in free_index else float(q_numeric[idx])
            rot = parent_rot @ ca.DM(local.rotation) @ _joint_motion(robot, joint_id, angle)
            pos = parent_pos + parent_rot @ ca.DM(local.translation)
        placements[joint_id] = (rot, pos)
        inertia = model.inertias[joint_id]
        mass = float(inertia.mass)
        if mass == 0.0:
            continue
        com = pos + rot @ ca.DM(inertia.lever)
        com_dot = _time_derivative(com, theta, theta_dot)
        com_ddot = (_time_derivative(com_dot, theta, theta_dot)
                    + ca.jtimes(com_dot, theta_dot, theta_ddot))
        rot_dot = ca.reshape(_time_derivative(ca.vec(rot), theta, theta_dot), 3, 3)
        omega_hat = rot_dot @ rot.T
        omega = ca.vertcat(omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0])
        omega_dot = (_time_derivative(omega, theta, theta_dot)
                     + ca.jtimes(omega, theta_dot, theta_ddot))
        world_inertia = rot @ ca.DM(inertia.inertia) @ rot.T
        force = mass * (com_ddot - gravity)
        moment = (_cross(com - base_position, force) + world_inertia @ omega_dot
                  + _cross(omega, world_inertia @ omega))
        total += ca.vertcat(force, moment)
    return total


def _generalised(height_fn: HeightFunction, wheels: Wheels, n_arm: int, state: ca.SX,
                 q: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``theta, theta_dot, theta_ddot`` of a state (eq. 16, 34, implicit posture rates)."""
    x, y, heading, v, heading_rate = (state[i] for i in range(5))
    angles, rates = state[5:5 + n_arm], state[5 + n_arm:5 + 2 * n_arm]
    p = ca.vertcat(x, y, heading)
    residual = posture_residual(height_fn, wheels, q, p)
    f_q, f_p = ca.jacobian(residual, q), ca.jacobian(residual, p)
    pitch = q[2]
    ch, sh, cp, sp = ca.cos(heading), ca.sin(heading), ca.cos(pitch), ca.sin(pitch)
    p_dot = ca.vertcat(v * cp * ch, v * cp * sh, heading_rate)
    q_dot = -ca.solve(f_q, f_p @ p_dot)
    w, w_dot = ca.vertcat(q, p), ca.vertcat(q_dot, p_dot)
    direction = ca.SX.sym("w_dot", 6)
    curvature = ca.jtimes(ca.jtimes(residual, w, direction), w, direction)
    quadratic = ca.substitute(curvature, direction, ca.densify(w_dot))
    pitch_dot = q_dot[2]
    vdot, heading_accel = u[0], u[1]
    p_ddot = ca.vertcat(vdot * cp * ch - v * sp * pitch_dot * ch - v * cp * sh * heading_rate,
                        vdot * cp * sh - v * sp * pitch_dot * sh + v * cp * ch * heading_rate,
                        heading_accel)
    q_ddot = -ca.solve(f_q, f_p @ p_ddot + quadratic)
    theta = ca.vertcat(x, y, q[0], heading, q[1], q[2], angles)
    theta_dot = ca.vertcat(p_dot[0], p_dot[1], q_dot[0], heading_rate, q_dot[1], q_dot[2],
                           rates)
    theta_ddot = ca.vertcat(p_ddot[0], p_ddot[1], q_ddot[0], heading_accel, q_ddot[1],
                            q_ddot[2], u[2:2 + n_arm])
    return theta, theta_dot, theta_ddot


def _contact_matrix(height_fn: HeightFunction, wheels: Wheels, state: ca.SX, q: ca.SX
                    ) -> ca.SX:
    """``A`` (6 x 3n) in ``C`` order ``[T, N, L]`` (eq. 17-18, 28; lateral columns).

    What a contact does not carry (:attr:`Wheels.carries`) is a zero column.
    """
    p = state[0:3]
    points = contact_points(height_fn, wheels, q, p)[0]
    n = points.size1()
    carries = wheels.carries
    axle = rotation(p[2], q[1], q[2])[:, 1]
    centre = ca.vertcat(p[0], p[1], q[0])
    slope = _slope_function(height_fn)
    columns: dict[str, list[ca.SX]] = {"T": [], "N": [], "L": []}
    levers = []
    for i in range(n):
        g_xy = slope(points[i, 0], points[i, 1])
        normal = ca.vertcat(-g_xy[0], -g_xy[1], 1.0)
        normal = normal / ca.norm_2(normal)
        traction = _cross(axle, normal)
        traction = traction / ca.norm_2(traction)
        columns["T"].append(traction)
        columns["N"].append(normal)
        columns["L"].append(_cross(normal, traction))
        levers.append(points[i, :].T - centre)
    carried = {"T": carries[:, 0], "N": np.ones(n, dtype=bool), "L": carries[:, 1]}
    blocks = []
    for name in ("T", "N", "L"):
        for i in range(n):
            force = columns[name][i]
            blocks.append(ca.vertcat(force, _cross(levers[i], force)) if carried[name][i]
                          else ca.SX.zeros(6))
    return ca.horzcat(*blocks)


@lru_cache(maxsize=8)
def symbolic_model(robot: Robot, terrain: Terrain) -> SymbolicModel:
    """The CasADi functions of ``robot`` on ``terrain`` (module docstring); built once each.

    Raises
    ------
    InputError
        Unsupported terrain (:func:`terrain_height`) or arm joint type.
    """
    height_fn = terrain_height(terrain)
    wheels = robot.wheels
    n_arm = robot.n_arm
    state = ca.SX.sym("X", 5 + 2 * n_arm)
    q = ca.SX.sym("q", 3)
    u = ca.SX.sym("u", 2 + n_arm)
    p = ca.SX.sym("p", 3)
    residual = ca.Function("posture_residual", [q, p],
                           [posture_residual(height_fn, wheels, q, p)], ["q", "p"], ["F"])
    theta, theta_dot, theta_ddot = _generalised(height_fn, wheels, n_arm, state, q, u)
    generalised = ca.Function("generalised", [state, q, u], [theta, theta_dot, theta_ddot],
                              ["X", "q", "u"], ["theta", "theta_dot", "theta_ddot"])
    n_theta = 6 + n_arm
    th, thd, thdd = (ca.SX.sym(n, n_theta) for n in ("theta", "theta_dot", "theta_ddot"))
    wrench = ca.Function("required_wrench", [th, thd, thdd],
                         [_multibody_wrench(robot, th, thd, thdd)],
                         ["theta", "theta_dot", "theta_ddot"], ["D"])
    matrix = ca.Function("contact_matrix", [state, q],
                         [_contact_matrix(height_fn, wheels, state, q)], ["X", "q"], ["A"])
    knot = ca.Function(
        "knot", [state, q, u],
        [residual(q, state[0:3]), matrix(state, q), wrench(theta, theta_dot, theta_ddot)],
        ["X", "q", "u"], ["F", "A", "D"])
    return SymbolicModel(n_arm=n_arm, residual=residual, generalised=generalised,
                         wrench=wrench, matrix=matrix, knot=knot)
