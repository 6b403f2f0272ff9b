"""The evolution model: integrate a state over one step under a constant control (eq. 16).

``v``, ``heading_rate`` and the arm follow exactly (constant accelerations); the horizontal
position integrates the unicycle ``(x, y)' = v cos(pitch) (cos heading, sin heading)`` (see
mm_fac.conventions) with classical Runge-Kutta, the pitch at each stage from the exact posture.
Vectorised over many candidate controls from one state: the posture solves of all candidates
run together (the first stage, the start pose, is solved once for all).
"""

from __future__ import annotations

import numpy as np

from mm_fac.errors import InputError
from mm_fac.motion import posture
from mm_fac.motion.state import State
from mm_fac.robot.wheels import Wheels
from mm_fac.world.terrain import Terrain


def integrate(terrain: Terrain, wheels: Wheels | np.ndarray, state: State, controls: np.ndarray,
              dt: float) -> list[State]:
    """States after ``dt`` [s] from ``state`` under each row of ``controls``.

    Parameters
    ----------
    terrain : Terrain
        Ground (the pitch of each stage comes from the exact posture).
    wheels : Wheels or np.ndarray
        The robot's wheels (:class:`~mm_fac.robot.wheels.Wheels`), or (n, 3) point contacts
        in B [m].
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
    _check(state, controls, dt)
    # the first stage is the start pose for every control: one posture solve serves them all
    start_pitch = posture.exact(terrain, wheels, np.array([state.x]),
                                np.array([state.y]), np.array([state.heading])).pitch
    return _integrate_rows(terrain, wheels, [state] * controls.shape[0], controls, dt,
                           np.repeat(start_pitch, controls.shape[0]))


def integrate_pairs(terrain: Terrain, wheels: Wheels | np.ndarray, states: list[State],
                    controls: np.ndarray, dt: float, start_pitch: np.ndarray | None = None
                    ) -> list[State]:
    """The state after ``dt`` [s] from ``states[i]`` under ``controls[i]``, for every ``i``.

    :func:`integrate` with a start state per control (one batch of posture solves); same
    parameters otherwise, ``states`` all with the same number of arm joints. ``start_pitch``
    (k,) [rad]: the exact posture's pitch at each start if already known (else solved here).
    """
    controls = np.atleast_2d(np.asarray(controls, dtype=float))
    if len(states) != controls.shape[0]:
        raise InputError(f"{len(states)} states for {controls.shape[0]} controls")
    for state in states[:1]:
        _check(state, controls, dt)
    if start_pitch is None:
        start_pitch = posture.exact(terrain, wheels, np.array([s.x for s in states]),
                                    np.array([s.y for s in states]),
                                    np.array([s.heading for s in states])).pitch
    return _integrate_rows(terrain, wheels, states, controls, dt,
                           np.asarray(start_pitch, dtype=float))


def _check(state: State, controls: np.ndarray, dt: float) -> None:
    if not dt > 0:
        raise InputError(f"dt must be > 0 s, got {dt!r}")
    if controls.shape[1] not in (2, 2 + state.n_arm):
        raise InputError(f"controls must have 2 or {2 + state.n_arm} columns, got "
                         f"{controls.shape}")


def _integrate_rows(terrain: Terrain, wheels: Wheels | np.ndarray, states: list[State],
                    controls: np.ndarray, dt: float, start_pitch: np.ndarray) -> list[State]:
    """Row ``i``: ``states[i]`` under ``controls[i]`` for ``dt`` (RK4 on the unicycle)."""
    n = controls.shape[0]
    x0 = np.array([s.x for s in states])
    y0 = np.array([s.y for s in states])
    heading0 = np.array([s.heading for s in states])
    v0 = np.array([s.v for s in states])
    rate0 = np.array([s.heading_rate for s in states])
    n_arm = states[0].n_arm
    vdot, heading_accel = controls[:, 0], controls[:, 1]

    def speeds(t: float) -> tuple[np.ndarray, np.ndarray]:
        return v0 + vdot * t, heading0 + rate0 * t + 0.5 * heading_accel * t**2

    def velocity(xy: np.ndarray, t: float) -> np.ndarray:
        v, heading = speeds(t)
        pitch = posture.exact(terrain, wheels, xy[:, 0], xy[:, 1], heading).pitch
        return (v * np.cos(pitch))[:, None] * np.stack([np.cos(heading), np.sin(heading)], 1)

    xy = np.stack([x0, y0], 1)
    k1 = (v0 * np.cos(start_pitch))[:, None] * np.stack([np.cos(heading0), np.sin(heading0)], 1)
    k2 = velocity(xy + 0.5 * dt * k1, 0.5 * dt)
    k3 = velocity(xy + 0.5 * dt * k2, 0.5 * dt)
    k4 = velocity(xy + dt * k3, dt)
    xy = xy + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    v, heading = speeds(dt)
    heading_rate = rate0 + heading_accel * dt
    angles0 = np.array([s.arm_angles for s in states]).reshape(n, n_arm)
    rates0 = np.array([s.arm_rates for s in states]).reshape(n, n_arm)
    if controls.shape[1] == 2 + n_arm and n_arm:
        arm_accel = controls[:, 2:]
    else:
        arm_accel = np.zeros((n, n_arm))
    arm_angles = angles0 + rates0 * dt + 0.5 * arm_accel * dt**2
    arm_rates = rates0 + arm_accel * dt
    return [State(xy[i, 0], xy[i, 1], heading[i], v[i], heading_rate[i],
                  arm_angles=arm_angles[i], arm_rates=arm_rates[i])
            for i in range(n)]
