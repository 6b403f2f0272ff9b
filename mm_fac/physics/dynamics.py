r"""Required wrench ``D(u) = D0 + J u`` at the chassis CoM, in W (paper eq. 19-28, 37-38).

``D`` is the wrench that the wheel contacts must apply for the commanded motion under
gravity (see mm_fac.conventions): ``A C = D``. For one state it is affine in the control ``u``.

Three functions, two independent paths for the mobile manipulator:

- :func:`base_wrench`: Newton-Euler of the rigid chassis (eq. 19-27, with the gravity that
  eq. 28 omits), written out by hand;
- :func:`arm_reaction_wrench`: the arm's wrench on the chassis ``F0, M0`` (eq. 37-38), by
  Pinocchio's RNEA on the arm alone with its base moving with the chassis mount;
- :func:`required_wrench`: Pinocchio's RNEA on the composed free-flyer model (chassis + arm).

``required_wrench == base_wrench + arm_reaction_wrench`` (tested to 1e-9).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from mm_fac.conventions import GRAVITY
from mm_fac.errors import InputError
from mm_fac.motion.kinematics import BaseMotion, BaseMotionBatch
from mm_fac.motion.state import State
from mm_fac.robot.model import Robot
from mm_fac.vectors import cross


@dataclass(frozen=True)
class Wrench:
    """An affine wrench ``[F; M](u) = offset + gain @ u`` at the chassis CoM, in W.

    Attributes
    ----------
    offset : np.ndarray
        (6,) force [N] then moment [N m] at ``u = 0``.
    gain : np.ndarray
        (6, n_u) derivative w.r.t. the control ``u``.
    """

    offset: np.ndarray
    gain: np.ndarray

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Wrench for control ``u``, shape (6,)."""
        return self.offset + self.gain @ np.asarray(u, dtype=float)

    def __add__(self, other: Wrench) -> Wrench:
        return Wrench(self.offset + other.offset, self.gain + other.gain)


def rigid_body_wrench(mass: float, inertia_body: np.ndarray, motion: BaseMotion) -> Wrench:
    r"""Newton-Euler wrench of a rigid body whose CoM is the chassis CoM (eq. 19-27).

    .. math::

        F = m (a - g), \qquad M = I \dot\Omega + \Omega \times I \Omega,
        \quad I = R I_B R^T,

    which are eq. 22-27 (Euler's equations, written in W) with the gravity of eq. 19.
    """
    inertia = motion.rotation @ inertia_body @ motion.rotation.T
    omega = motion.angular_velocity
    offset = np.concatenate([
        mass * (motion.com_accel_offset - GRAVITY),
        inertia @ motion.angular_accel_offset + cross(omega, inertia @ omega),
    ])
    gain = np.vstack([mass * motion.com_accel_gain, inertia @ motion.angular_accel_gain])
    return Wrench(offset, gain)


def base_wrench(robot: Robot, motion: BaseMotion) -> Wrench:
    """Required wrench of the chassis alone (eq. 19-27), from the URDF's chassis inertia."""
    return rigid_body_wrench(robot.base_mass, robot.base_inertia, motion)


def _free_flyer_motion(motion: BaseMotion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pinocchio free-flyer velocity and affine acceleration of the chassis motion.

    Pinocchio's free-flyer velocity is ``(R^T v, R^T Omega)`` (local frame) and its
    acceleration the derivative of that: linear part ``R^T a - (R^T Omega) x (R^T v)``.
    """
    rt = motion.rotation.T
    v_local, w_local = rt @ motion.com_velocity, rt @ motion.angular_velocity
    lin_offset = rt @ motion.com_accel_offset - cross(w_local, v_local)
    return (
        np.concatenate([v_local, w_local]),
        np.concatenate([lin_offset, rt @ motion.angular_accel_offset]),
        np.vstack([rt @ motion.com_accel_gain, rt @ motion.angular_accel_gain]),
    )


def _free_flyer_wrench(model: pin.Model, q: np.ndarray, arm_v: np.ndarray,
                       motion: BaseMotion, state: State) -> Wrench:
    """RNEA wrench at the free-flyer of ``model`` moving with the chassis, in W (affine).

    ``q`` holds the arm angles already; the free-flyer pose is set from ``motion``; ``arm_v``
    are the velocity indices of the arm joints (arm accelerations are controls 2..).
    """
    n_u = motion.n_controls
    v_ff, a_ff_offset, a_ff_gain = _free_flyer_motion(motion)
    q = q.copy()
    q[:3] = motion.com_position
    q[3:7] = pin.Quaternion(motion.rotation).coeffs()
    v = np.zeros(model.nv)
    a_offset = np.zeros(model.nv)
    a_gain = np.zeros((model.nv, n_u))
    v[:6], a_offset[:6], a_gain[:6] = v_ff, a_ff_offset, a_ff_gain
    if arm_v.size:
        v[arm_v] = state.arm_rates
        if n_u >= 2 + state.n_arm:
            a_gain[arm_v, 2:2 + state.n_arm] = np.eye(state.n_arm)
    tau0, gain_local = _rnea_affine(model, q, v, a_offset, a_gain)
    return Wrench(_to_world(motion.rotation, tau0), _to_world(motion.rotation, gain_local))


def _rnea_affine(model: pin.Model, q: np.ndarray, v: np.ndarray, a_offset: np.ndarray,
                 a_gain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free-flyer part of RNEA, ``tau[:6] = M[:6] a + b``, affine in ``u``."""
    data = _scratch_data(model)
    tau0 = pin.rnea(model, data, q, v, a_offset)[:6].copy()
    mass_matrix = pin.crba(model, data, q)
    mass_matrix = np.triu(mass_matrix) + np.triu(mass_matrix, 1).T
    return tau0, mass_matrix[:6] @ a_gain


@lru_cache(maxsize=32)
def _scratch_data(model: pin.Model) -> pin.Data:
    """Pinocchio work space of ``model``, made once (``createData`` costs more than RNEA)."""
    return model.createData()


def _to_world(rotation: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Rotate a (6,) or (6, k) local-frame wrench to W (same reference point)."""
    out = np.empty_like(local)
    out[:3] = rotation @ local[:3]
    out[3:] = rotation @ local[3:]
    return out


def _check(robot: Robot, state: State) -> None:
    if state.n_arm != robot.n_arm:
        raise InputError(
            f"state has {state.n_arm} arm joints but robot {robot.name!r} has {robot.n_arm}")


def required_wrench(robot: Robot, motion: BaseMotion, state: State) -> Wrench:
    """Required contact wrench of chassis plus arm: RNEA on the composed free-flyer model.

    The free-flyer's generalised force ``tau[:6]`` is the external wrench at B's origin (the
    chassis CoM), in B, that produces the motion under gravity; rotated to W it is ``D``.
    """
    _check(robot, state)
    return _free_flyer_wrench(robot.model, robot.configuration(state.arm_angles),
                              _arm_v_indices(robot), motion, state)


def _arm_v_indices(robot: Robot) -> np.ndarray:
    model = robot.model
    return np.array([model.joints[model.getJointId(n)].idx_v for n in robot.arm_joint_names],
                    dtype=int)


@lru_cache(maxsize=16)
def _floating_arm(robot: Robot) -> pin.Model:
    """The arm alone, carried by a massless free-flyer placed at the chassis CoM.

    The arm's root sits at the robot's mount pose in B (``arm_mount``, ``arm_mount_rotation``).
    """
    root = pin.Model()
    root.name = "floating_arm"
    joint = root.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "carrier")
    root.appendBodyToJoint(joint, pin.Inertia.Zero(), pin.SE3.Identity())
    frame = root.addJointFrame(joint)
    mount = pin.SE3(np.asarray(robot.arm_mount_rotation, dtype=float),
                    np.asarray(robot.arm_mount, dtype=float))
    return pin.appendModel(root, robot.arm_model, frame, mount)


def arm_reaction_wrench(robot: Robot, motion: BaseMotion, state: State) -> Wrench:
    """``F0, M0`` of eq. 37-38: the wrench the chassis must supply to move the arm.

    RNEA on the arm alone, its base carried by the chassis: the free-flyer placed at the
    chassis CoM with the chassis's motion, carrying the arm at its mount, with no mass of its
    own. Adding it to :func:`base_wrench` gives the required wrench of the whole robot, as in
    eq. 37-38 (``m a + F0``, ``I Omega_dot + ... + M0``). A locked arm (:meth:`Robot.locked`)
    sits at its held angles with zero joint rates and accelerations. Zero without an arm.
    """
    _check(robot, state)
    n_u = motion.n_controls
    if robot.arm_model is None:
        return Wrench(np.zeros(6), np.zeros((6, n_u)))
    floating = _floating_arm(robot)
    q = pin.neutral(floating)
    if robot.is_locked:
        q[7:] = robot.held_arm_angles
        return _free_flyer_wrench(floating, q, np.zeros(0, dtype=int), motion, state)
    q[7:] = state.arm_angles
    return _free_flyer_wrench(floating, q, 6 + np.arange(robot.n_arm), motion, state)


def required_wrench_batch(robot: Robot, motions: BaseMotionBatch, states: Sequence[State]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`required_wrench` of many states: offsets ``D0`` (k, 6) and gains ``J`` (k, 6, n_u).

    The free-flyer motions are computed for all states at once; RNEA and CRBA run per state
    (each about a microsecond) on one reused work space.
    """
    for state in states:
        _check(robot, state)
    model = robot.model
    n_u = motions.n_controls
    k = len(states)
    v_ff, a_ff_offset, a_ff_gain = _free_flyer_motion_batch(motions)
    arm_v, arm_q = _arm_v_indices(robot), robot.arm_q_indices()
    n_arm = robot.n_arm
    q = np.tile(robot.configuration(None), (k, 1))
    q[:, :3] = motions.com_position
    v = np.zeros((k, model.nv))
    a_offset = np.zeros((k, model.nv))
    a_gain = np.zeros((k, model.nv, n_u))
    v[:, :6], a_offset[:, :6], a_gain[:, :6] = v_ff, a_ff_offset, a_ff_gain
    if n_arm:
        q[:, arm_q] = [s.arm_angles for s in states]
        v[:, arm_v] = [s.arm_rates for s in states]
        if n_u >= 2 + n_arm:
            a_gain[:, arm_v, 2:2 + n_arm] = np.eye(n_arm)
    tau0 = np.empty((k, 6))
    gain_local = np.empty((k, 6, n_u))
    for i in range(k):
        q[i, 3:7] = pin.Quaternion(motions.rotation[i]).coeffs()
        tau0[i], gain_local[i] = _rnea_affine(model, q[i], v[i], a_offset[i], a_gain[i])
    return _to_world_batch(motions.rotation, tau0), _to_world_batch(motions.rotation, gain_local)


def _free_flyer_motion_batch(motions: BaseMotionBatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_free_flyer_motion` of a batch: (k, 6), (k, 6), (k, 6, n_u)."""
    rt = motions.rotation.transpose(0, 2, 1)
    v_local = np.einsum("kij,kj->ki", rt, motions.com_velocity)
    w_local = np.einsum("kij,kj->ki", rt, motions.angular_velocity)
    lin_offset = (np.einsum("kij,kj->ki", rt, motions.com_accel_offset)
                  - cross(w_local.T, v_local.T).T)
    return (
        np.concatenate([v_local, w_local], axis=1),
        np.concatenate([lin_offset, np.einsum("kij,kj->ki", rt, motions.angular_accel_offset)],
                       axis=1),
        np.concatenate([rt @ motions.com_accel_gain, rt @ motions.angular_accel_gain], axis=1),
    )


def _to_world_batch(rotation: np.ndarray, local: np.ndarray) -> np.ndarray:
    """:func:`_to_world` of a batch: ``rotation`` (k, 3, 3), ``local`` (k, 6) or (k, 6, n)."""
    if local.ndim == 2:
        return np.concatenate([np.einsum("kij,kj->ki", rotation, local[:, :3]),
                               np.einsum("kij,kj->ki", rotation, local[:, 3:])], axis=1)
    return np.concatenate([rotation @ local[:, :3], rotation @ local[:, 3:]], axis=1)
