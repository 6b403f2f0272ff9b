r"""Base kinematics: chassis CoM and angular motion for a state and controls (eq. 16, 34).

The horizontal motion is the unicycle of mm_fac.conventions with ``v`` along the forward axis
``f = R e_x`` (eq. 34, without eq. 16's singular ``y' = x' tan(alpha)``):

.. math::

    \dot x = v \cos(\mathrm{pitch}) \cos(\mathrm{heading}), \quad
    \dot y = v \cos(\mathrm{pitch}) \sin(\mathrm{heading}), \quad
    \ddot{\mathrm{heading}} = u_2, \quad \dot v = u_1,

and ``q = (z, roll, pitch)`` follows the terrain through the exact posture (eq. 1, 3) by the
chain rule: ``q_dot = Q p_dot``, ``q_ddot = Q p_ddot + p_dot^T H p_dot`` with ``Q, H`` the first
and second derivatives of the posture w.r.t. ``p = (x, y, heading)``. On a plane this is
exactly eq. 34 (the CoM velocity is ``v f``).

For a fixed state, every acceleration is affine in ``u = (vdot, heading_accel, arm accels...)``;
:class:`BaseMotion` holds that affine form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.errors import InputError
from mm_fac.motion import posture as posture_mod
from mm_fac.motion.posture import Posture
from mm_fac.motion.state import State
from mm_fac.robot.wheels import Wheels
from mm_fac.world.terrain import Terrain


@dataclass(frozen=True)
class BaseMotion:
    """Chassis motion at one state, affine in the control ``u`` (exact for that state).

    All vectors are in W; the reference point is the chassis CoM (B's origin).

    Attributes
    ----------
    posture : Posture
        Exact posture at the state (scalar fields).
    rotation : np.ndarray
        ``R`` (B -> W), shape (3, 3).
    com_position, com_velocity : np.ndarray
        Chassis CoM position [m] and velocity [m/s], shape (3,).
    angular_velocity : np.ndarray
        Chassis angular velocity ``Omega`` [rad/s], shape (3,).
    posture_rates : np.ndarray
        ``(z_dot, roll_dot, pitch_dot)`` [m/s, rad/s, rad/s].
    com_accel_offset, com_accel_gain : np.ndarray
        CoM acceleration ``a(u) = offset + gain @ u`` [m/s^2]; shapes (3,), (3, n_u).
    angular_accel_offset, angular_accel_gain : np.ndarray
        Angular acceleration ``Omega_dot(u)`` [rad/s^2]; shapes (3,), (3, n_u).
    """

    posture: Posture
    rotation: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    angular_velocity: np.ndarray
    posture_rates: np.ndarray
    com_accel_offset: np.ndarray
    com_accel_gain: np.ndarray
    angular_accel_offset: np.ndarray
    angular_accel_gain: np.ndarray

    @property
    def n_controls(self) -> int:
        """Length of the control vector ``u``."""
        return int(self.com_accel_gain.shape[1])

    def com_accel(self, u: np.ndarray) -> np.ndarray:
        """CoM acceleration in W for control ``u`` [m/s^2]."""
        return self.com_accel_offset + self.com_accel_gain @ np.asarray(u, float)

    def angular_accel(self, u: np.ndarray) -> np.ndarray:
        """Chassis angular acceleration in W for control ``u`` [rad/s^2]."""
        return self.angular_accel_offset + self.angular_accel_gain @ np.asarray(u, float)


def euler_rate_axes(heading: float, pitch: float) -> np.ndarray:
    """Columns: W-frame axes of the roll, pitch and heading rates (``R = Rz Ry Rx``).

    ``Omega = roll_dot * e_roll + pitch_dot * e_pitch + heading_dot * e_z``; shape (3, 3).
    """
    ch, sh, cp, sp = np.cos(heading), np.sin(heading), np.cos(pitch), np.sin(pitch)
    return np.array([[ch * cp, -sh, 0.0], [sh * cp, ch, 0.0], [-sp, 0.0, 1.0]])


def base_motion(terrain: Terrain, wheels: Wheels | np.ndarray, state: State,
                n_controls: int | None = None,
                derivs: posture_mod.PostureDerivatives | None = None) -> BaseMotion:
    """Affine chassis motion at ``state`` (eq. 16, 34 with the exact posture).

    Parameters
    ----------
    terrain : Terrain
        Ground surface.
    wheels : Wheels or np.ndarray
        The robot's wheels (:class:`~mm_fac.robot.wheels.Wheels`), or (n, 3) point contacts
        in B [m].
    state : State
        Base pose, speeds and arm state.
    n_controls : int, optional
        Length of ``u``; default ``2 + state.n_arm``. Arm columns are zero here (the arm does
        not move the chassis kinematically).
    derivs : PostureDerivatives, optional
        The exact posture derivatives at the state, if already computed (batched callers).
    """
    n_u = 2 + state.n_arm if n_controls is None else int(n_controls)
    if n_u < 2:
        raise InputError(f"n_controls must be >= 2, got {n_u}")
    if derivs is None:
        derivs = posture_mod.derivatives(terrain, wheels, state.x, state.y,
                                         state.heading)
    batch = posture_mod.PostureDerivatives(derivs.posture, derivs.value[None],
                                           derivs.jacobian[None], derivs.hessian[None])
    return base_motion_batch([state], n_u, batch).at(0, derivs.posture)


@dataclass(frozen=True)
class BaseMotionBatch:
    """:class:`BaseMotion` of ``k`` states at once: every field with a leading axis ``k``.

    Attributes
    ----------
    posture : Posture
        Exact postures of the states, fields of shape ``(k,)``.
    rotation : np.ndarray
        (k, 3, 3) ``R`` (B -> W).
    com_position, com_velocity, angular_velocity, posture_rates : np.ndarray
        (k, 3) each, as in :class:`BaseMotion`.
    com_accel_offset, angular_accel_offset : np.ndarray
        (k, 3).
    com_accel_gain, angular_accel_gain : np.ndarray
        (k, 3, n_u).
    """

    posture: Posture
    rotation: np.ndarray
    com_position: np.ndarray
    com_velocity: np.ndarray
    angular_velocity: np.ndarray
    posture_rates: np.ndarray
    com_accel_offset: np.ndarray
    com_accel_gain: np.ndarray
    angular_accel_offset: np.ndarray
    angular_accel_gain: np.ndarray

    def __len__(self) -> int:
        return int(self.rotation.shape[0])

    @property
    def n_controls(self) -> int:
        """Length of the control vector ``u``."""
        return int(self.com_accel_gain.shape[2])

    def at(self, index: int, posture: Posture) -> BaseMotion:
        """The motion of state ``index``, with that state's ``posture`` (scalar fields)."""
        return BaseMotion(
            posture, self.rotation[index], self.com_position[index],
            self.com_velocity[index], self.angular_velocity[index], self.posture_rates[index],
            self.com_accel_offset[index], self.com_accel_gain[index],
            self.angular_accel_offset[index], self.angular_accel_gain[index])


def base_motion_batch(states: list[State], n_controls: int,
                      derivs: posture_mod.PostureDerivatives) -> BaseMotionBatch:
    """:func:`base_motion` of many states at once (eq. 16, 34), vectorised over the states.

    Parameters
    ----------
    states : list of State
        ``k`` states.
    n_controls : int
        Length of ``u`` (>= 2); arm columns are zero.
    derivs : PostureDerivatives
        Exact posture derivatives of the states, a batch of shape ``(k,)`` (in state order).
    """
    n_u = int(n_controls)
    if n_u < 2:
        raise InputError(f"n_controls must be >= 2, got {n_u}")
    k = len(states)
    heading = np.array([s.heading for s in states])
    v = np.array([s.v for s in states])
    heading_rate = np.array([s.heading_rate for s in states])
    q_jac, q_hess = derivs.jacobian, derivs.hessian
    pitch = derivs.value[:, 2]
    ch, sh, cp, sp = np.cos(heading), np.sin(heading), np.cos(pitch), np.sin(pitch)

    p_dot = np.stack([v * cp * ch, v * cp * sh, heading_rate], axis=1)
    q_dot = np.einsum("kia,ka->ki", q_jac, p_dot)
    pitch_dot = q_dot[:, 2]

    p_ddot_offset = np.stack([
        v * (-sp * pitch_dot * ch - cp * sh * heading_rate),
        v * (-sp * pitch_dot * sh + cp * ch * heading_rate),
        np.zeros(k),
    ], axis=1)
    p_ddot_gain = np.zeros((k, 3, n_u))
    p_ddot_gain[:, 0, 0] = cp * ch
    p_ddot_gain[:, 1, 0] = cp * sh
    p_ddot_gain[:, 2, 1] = 1.0

    quad = np.einsum("kiab,ka,kb->ki", q_hess, p_dot, p_dot)
    q_ddot_offset = np.einsum("kia,ka->ki", q_jac, p_ddot_offset) + quad
    q_ddot_gain = q_jac @ p_ddot_gain

    com_velocity = np.stack([p_dot[:, 0], p_dot[:, 1], q_dot[:, 0]], axis=1)
    com_accel_offset = np.stack([p_ddot_offset[:, 0], p_ddot_offset[:, 1],
                                 q_ddot_offset[:, 0]], axis=1)
    com_accel_gain = np.stack([p_ddot_gain[:, 0], p_ddot_gain[:, 1], q_ddot_gain[:, 0]], axis=1)

    zero = np.zeros(k)
    axes = np.stack([
        np.stack([ch * cp, -sh, zero], axis=1),
        np.stack([sh * cp, ch, zero], axis=1),
        np.stack([-sp, zero, zero + 1.0], axis=1),
    ], axis=1)
    eta_dot = np.stack([q_dot[:, 1], q_dot[:, 2], heading_rate], axis=1)
    axes_dot = np.stack([
        np.stack([-sh * cp * heading_rate - ch * sp * pitch_dot, -ch * heading_rate, zero], 1),
        np.stack([ch * cp * heading_rate - sh * sp * pitch_dot, -sh * heading_rate, zero], 1),
        np.stack([-cp * pitch_dot, zero, zero], 1),
    ], axis=1)
    eta_ddot_offset = np.stack([q_ddot_offset[:, 1], q_ddot_offset[:, 2],
                                p_ddot_offset[:, 2]], axis=1)
    eta_ddot_gain = np.stack([q_ddot_gain[:, 1], q_ddot_gain[:, 2], p_ddot_gain[:, 2]], axis=1)
    angular_velocity = np.einsum("kia,ka->ki", axes, eta_dot)
    angular_accel_offset = (np.einsum("kia,ka->ki", axes, eta_ddot_offset)
                            + np.einsum("kia,ka->ki", axes_dot, eta_dot))
    angular_accel_gain = axes @ eta_ddot_gain

    x = np.array([s.x for s in states])
    y = np.array([s.y for s in states])
    return BaseMotionBatch(
        posture=derivs.posture,
        rotation=posture_mod.rotation_matrix(heading=heading, roll=derivs.value[:, 1],
                                             pitch=pitch),
        com_position=np.stack([x, y, derivs.value[:, 0]], axis=1),
        com_velocity=com_velocity,
        angular_velocity=angular_velocity,
        posture_rates=q_dot,
        com_accel_offset=com_accel_offset,
        com_accel_gain=com_accel_gain,
        angular_accel_offset=angular_accel_offset,
        angular_accel_gain=angular_accel_gain,
    )
