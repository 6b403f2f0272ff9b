"""One state's stability problem, built once: the affine maps and the linear constraints.

``stability_map(robot, terrain, state)`` chains posture -> base kinematics -> required wrench
-> contact forces -> constraints (see mm_fac.conventions). Everything in it is exact for the
state and affine in the control ``u``; counting (FAC), plotting and planning read from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mm_fac import contact, dynamics, kinematics, posture, tipover
from mm_fac.errors import InputError
from mm_fac.robot import Robot
from mm_fac.state import State
from mm_fac.terrain import Terrain

ARM_MODES = ("free", "locked")


@dataclass(frozen=True)
class StabilityMap:
    """The affine stability problem of one state.

    Attributes
    ----------
    state : State
        The state.
    arm_mode : str
        ``"free"`` (arm accelerations are controls) or ``"locked"`` (fixed at zero; the arm
        still contributes its mass and pose). Base-only robots use ``"locked"``.
    motion : kinematics.BaseMotion
        Chassis motion, affine in ``u``.
    wrench : dynamics.Wrench
        Required wrench ``D(u)`` at the chassis CoM, in W.
    forces : contact.ContactForces
        ``C(u)`` and the stability constraints ``G u <= h`` (eq. 33).
    tipover_geometry : tipover.TipoverAxes
        Support polygon axes about the whole robot's CoM.
    net_wrench : dynamics.Wrench
        Net gravity + inertia wrench about the whole robot's CoM (for tip-over).
    tipover_G, tipover_h : np.ndarray
        "Every force angle >= 0" as ``G u <= h`` (4 rows).
    """

    state: State
    arm_mode: str
    motion: kinematics.BaseMotion
    wrench: dynamics.Wrench
    forces: contact.ContactForces
    tipover_geometry: tipover.TipoverAxes
    net_wrench: dynamics.Wrench
    tipover_G: np.ndarray
    tipover_h: np.ndarray

    @property
    def G(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Stability constraint matrix (m, n_u)."""
        return self.forces.G

    @property
    def h(self) -> np.ndarray:
        """Stability constraint bounds (m,)."""
        return self.forces.h

    @property
    def n_controls(self) -> int:
        """Length of ``u``: 2, or 2 + n_arm with a free arm."""
        return self.motion.n_controls

    def tipover_margin(self, u: np.ndarray) -> float:
        """Force-angle measure for control ``u`` [N rad] (> 0 stable)."""
        return tipover.tipover_margin(self.tipover_geometry, self.net_wrench(u))


def stability_map(
    robot: Robot, terrain: Terrain, state: State, contact_model: str = "paper",
    rho: float = contact.DEFAULT_RHO, rcond: float = contact.DEFAULT_RCOND,
    arm_mode: str = "free", derivs: posture.PostureDerivatives | None = None,
) -> StabilityMap:
    """Build the affine stability problem of ``state`` (eq. 16-38).

    Parameters
    ----------
    robot : Robot
        Base, with or without an arm.
    terrain : Terrain
        Ground.
    state : State
        Pose, speeds, arm angles [rad] and rates [rad/s] (``robot.n_arm`` of them).
    contact_model : str
        ``"paper"`` or ``"lateral"`` (see mm_fac.conventions).
    rho : float
        Friction coefficient.
    rcond : float
        Relative cut-off of the truncated pseudo-inverse.
    arm_mode : str
        ``"free"``: ``u = (vdot, heading_accel, arm accels)``; ``"locked"``: ``u = (vdot,
        heading_accel)`` with the arm at rest relative to the chassis.
    derivs : PostureDerivatives, optional
        Exact posture derivatives at the state if already known (see :func:`stability_maps`).
    """
    if arm_mode not in ARM_MODES:
        raise InputError(f"arm_mode must be one of {ARM_MODES}, got {arm_mode!r}")
    if state.n_arm != robot.n_arm:
        raise InputError(
            f"state has {state.n_arm} arm joints but robot {robot.name!r} has {robot.n_arm}")
    if arm_mode == "locked" and np.any(state.arm_rates != 0):
        raise InputError("a locked arm has zero joint rates; got arm_rates="
                         f"{state.arm_rates.tolist()}")
    n_u = 2 + robot.n_arm if arm_mode == "free" else 2
    motion = kinematics.base_motion(terrain, robot.wheel_offsets, state, n_controls=n_u,
                                    derivs=derivs)
    wrench = dynamics.required_wrench(robot, motion, state)
    pose = motion.posture
    normals = terrain.normal(pose.contacts[:, 0], pose.contacts[:, 1])
    frames = contact.contact_frames(normals, pose.contacts, motion.com_position,
                                    motion.rotation)
    matrix = contact.contact_matrix(frames, contact_model)
    forces = contact.solve_contact(matrix, wrench, contact_model, rho, rcond)
    com = motion.com_position + motion.rotation @ robot.com(state.arm_angles)
    geometry = tipover.tipover_axes(pose.contacts, com)
    net = tipover.net_wrench_at_com(wrench, motion.com_position, com)
    tip_g, tip_h = tipover.tipover_constraints(geometry, net)
    return StabilityMap(state=state, arm_mode=arm_mode, motion=motion, wrench=wrench,
                        forces=forces, tipover_geometry=geometry, net_wrench=net,
                        tipover_G=tip_g, tipover_h=tip_h)


def stability_maps(
    robot: Robot, terrain: Terrain, states: Sequence[State], contact_model: str = "paper",
    rho: float = contact.DEFAULT_RHO, rcond: float = contact.DEFAULT_RCOND,
    arm_mode: str = "free",
) -> list[StabilityMap]:
    """:func:`stability_map` of many states, with one batched posture solve for all."""
    if not states:
        return []
    derivs = posture.derivatives(terrain, robot.wheel_offsets, [s.x for s in states],
                                 [s.y for s in states], [s.heading for s in states])
    return [stability_map(robot, terrain, s, contact_model, rho, rcond, arm_mode,
                          derivs=derivs.at(i)) for i, s in enumerate(states)]
