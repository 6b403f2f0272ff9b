"""The evolution model: integrate a state over one step under a constant control (eq. 16).

``v``, ``heading_rate`` and the arm follow exactly (constant accelerations); the horizontal
position integrates the unicycle ``(x, y)' = v cos(pitch) (cos heading, sin heading)`` (see
mm_fac.conventions) with classical Runge-Kutta, the pitch at each stage from the exact posture.
Vectorised over many candidate controls from one state: the posture solves of all candidates
run together (the first stage, the start pose, is solved once for all).
"""

from __future__ import annotations

import numpy as np

from mm_fac import posture
from mm_fac.errors import InputError
from mm_fac.state import State
from mm_fac.terrain import Terrain


def integrate(terrain: Terrain, wheel_offsets: np.ndarray, state: State, controls: np.ndarray,
              dt: float) -> list[State]:
    """States after ``dt`` [s] from ``state`` under each row of ``controls``.

    Parameters
    ----------
    terrain : Terrain
        Ground (the pitch of each stage comes from the exact posture).
    wheel_offsets : np.ndarray
        (4, 3) contact points in B [m].
    state : State
        Start state.
    controls : np.ndarray
        (k, n_u) controls ``(vdot, heading_accel, arm accels...)``; a locked or absent arm
        has ``n_u = 2`` (arm rates stay as they are, i.e. zero).
    dt : float
        Step [s], > 0.

    Raises
    ------
    OutOfMapError
        If a candidate leaves an elevation map (callers treat that candidate as infeasible).
    """
    controls = np.atleast_2d(np.asarray(controls, dtype=float))
    if not dt > 0:
        raise InputError(f"dt must be > 0 s, got {dt!r}")
    n_arm = state.n_arm
    if controls.shape[1] not in (2, 2 + n_arm):
        raise InputError(f"controls must have 2 or {2 + n_arm} columns, got {controls.shape}")
    vdot, heading_accel = controls[:, 0], controls[:, 1]

    def speeds(t: float) -> tuple[np.ndarray, np.ndarray]:
        v = state.v + vdot * t
        heading = state.heading + state.heading_rate * t + 0.5 * heading_accel * t**2
        return v, heading

    def velocity(xy: np.ndarray, t: float) -> np.ndarray:
        v, heading = speeds(t)
        pitch = posture.exact(terrain, wheel_offsets, xy[:, 0], xy[:, 1], heading).pitch
        return (v * np.cos(pitch))[:, None] * np.stack([np.cos(heading), np.sin(heading)], 1)

    xy = np.tile([state.x, state.y], (controls.shape[0], 1))
    # the first stage is the start pose for every control: one posture solve serves them all
    start_pitch = posture.exact(terrain, wheel_offsets, xy[:1, 0], xy[:1, 1],
                                np.array([state.heading])).pitch
    k1 = (state.v * np.cos(start_pitch))[:, None] * np.tile(
        [np.cos(state.heading), np.sin(state.heading)], (controls.shape[0], 1))
    k2 = velocity(xy + 0.5 * dt * k1, 0.5 * dt)
    k3 = velocity(xy + 0.5 * dt * k2, 0.5 * dt)
    k4 = velocity(xy + dt * k3, dt)
    xy = xy + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    v, heading = speeds(dt)
    heading_rate = state.heading_rate + heading_accel * dt
    if controls.shape[1] == 2 + n_arm and n_arm:
        arm_accel = controls[:, 2:]
    else:
        arm_accel = np.zeros((controls.shape[0], n_arm))
    arm_angles = state.arm_angles + state.arm_rates * dt + 0.5 * arm_accel * dt**2
    arm_rates = state.arm_rates + arm_accel * dt
    return [State(xy[i, 0], xy[i, 1], heading[i], v[i], heading_rate[i],
                  arm_angles=arm_angles[i], arm_rates=arm_rates[i])
            for i in range(controls.shape[0])]
