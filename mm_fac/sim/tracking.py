"""What the simulated robot is asked to do: a reference, a tracking law, wheel commands.

The reference along a trajectory, the unicycle tracking law, and the drive's wheel commands.

The reference between rows ``k`` and ``k + 1`` of a trajectory follows the row's constant
control exactly for the speeds, the heading and the arm (``v`` linear, heading and arm angles
quadratic in time) and a cubic Hermite curve for ``(x, y)`` through both rows with the
velocities ``v cos(pitch) (cos heading, sin heading)`` of the evolution model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.robot.drive import Drive

__all__ = ["Reference", "allocate_wheels", "tracking_command"]


@dataclass(frozen=True)
class Target:
    """The reference at one time.

    Pose [m, rad], speeds [m/s, rad/s], arm [rad, rad/s, rad/s^2].
    """

    x: float
    y: float
    heading: float
    v: float
    heading_rate: float
    arm: np.ndarray
    arm_rate: np.ndarray
    arm_accel: np.ndarray


@dataclass(frozen=True, eq=False)
class Reference:
    """A piecewise reference over rows ``time[k]``: states and the controls applied after them.

    Attributes
    ----------
    time : (K,) s
    x, y, heading, v, heading_rate, pitch : (K,) [m, m, rad, m/s, rad/s, rad]
    arm, arm_rate : (K, n_arm) [rad, rad/s]
    controls : (K, 2 + n_arm) ``(vdot, heading_accel, arm accels)``; ``n_u = 2`` for a robot
        without free arm joints.
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    v: np.ndarray
    heading_rate: np.ndarray
    pitch: np.ndarray
    arm: np.ndarray
    arm_rate: np.ndarray
    controls: np.ndarray

    @classmethod
    def from_trajectory(cls, trajectory: object, rows: np.ndarray | slice = slice(None),
                        start_time: float = 0.0) -> Reference:
        """The reference of a :class:`~mm_fac.trajectory.Trajectory`'s ``rows``.

        ``rows``: an index or mask of its states (default all); ``start_time`` [s] is added
        to its times (a plan executed from that time on).
        """
        t = trajectory

        def column(values: object) -> np.ndarray:
            return np.asarray(values, float)[rows]

        return cls(time=column(t.time) + start_time, x=column(t.x), y=column(t.y),
                   heading=column(t.heading), v=column(t.v),
                   heading_rate=column(t.heading_rate), pitch=column(t.pitch),
                   arm=column(t.arm_angles), arm_rate=column(t.arm_rates),
                   controls=column(t.controls))

    @classmethod
    def parked(cls, x: float, y: float, heading: float, arm: np.ndarray) -> Reference:
        """Standing still at one pose with the arm at ``arm`` [rad]."""
        arm = np.asarray(arm, dtype=float).reshape(1, -1)
        return cls(time=np.zeros(1), x=np.array([x]), y=np.array([y]),
                   heading=np.array([heading]), v=np.zeros(1), heading_rate=np.zeros(1),
                   pitch=np.zeros(1), arm=arm, arm_rate=np.zeros_like(arm),
                   controls=np.zeros((1, 2 + arm.shape[1])))

    @property
    def end(self) -> float:
        """Time of the last row [s]."""
        return float(self.time[-1])

    def at(self, t: float) -> Target:
        """The reference at time ``t`` [s].

        The first row before ``time[0]``, standing at the last row's pose (speeds 0) after the
        end.
        """
        n_arm = self.arm.shape[1]
        if t >= self.end or len(self.time) == 1:
            k = len(self.time) - 1
            zeros = np.zeros(n_arm)
            return Target(float(self.x[k]), float(self.y[k]), float(self.heading[k]), 0.0, 0.0,
                          self.arm[k].copy(), zeros, zeros)
        if t <= self.time[0]:
            t = float(self.time[0])
        k = int(np.searchsorted(self.time, t, side="right") - 1)
        tau = t - self.time[k]
        length = self.time[k + 1] - self.time[k]
        u = self.controls[k]
        vdot, heading_accel = u[0], u[1]
        arm_accel = u[2:2 + n_arm] if u.size >= 2 + n_arm else np.zeros(n_arm)
        heading = self.heading[k] + self.heading_rate[k] * tau + 0.5 * heading_accel * tau**2
        s = tau / length
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        vx, vy = self._velocity(k)
        vx1, vy1 = self._velocity(k + 1)
        x = h00 * self.x[k] + h10 * length * vx + h01 * self.x[k + 1] + h11 * length * vx1
        y = h00 * self.y[k] + h10 * length * vy + h01 * self.y[k + 1] + h11 * length * vy1
        return Target(float(x), float(y), float(heading), float(self.v[k] + vdot * tau),
                      float(self.heading_rate[k] + heading_accel * tau),
                      self.arm[k] + self.arm_rate[k] * tau + 0.5 * arm_accel * tau**2,
                      self.arm_rate[k] + arm_accel * tau, np.array(arm_accel, dtype=float))

    def _velocity(self, k: int) -> tuple[float, float]:
        speed = self.v[k] * np.cos(self.pitch[k])
        return speed * np.cos(self.heading[k]), speed * np.sin(self.heading[k])


def wrap(angle: float) -> float:
    """``angle`` [rad] in ``(-pi, pi]``."""
    return float(np.pi - np.mod(np.pi - angle, 2 * np.pi))


def tracking_command(target: Target, x: float, y: float, heading: float,
                     gains: tuple[float, float, float]) -> tuple[float, float]:
    """Commanded ``(v [m/s], heading_rate [rad/s])`` toward ``target`` from the pose.

    Kanayama's law with a heading term that also acts standing still:
    ``v = v_r cos(e_h) + k_x e_x``, ``w = w_r + k_y v_r e_y + k_h sin(e_h)``, ``(e_x, e_y)``
    the position error in the robot's frame, ``e_h`` the heading error.
    """
    k_x, k_y, k_h = gains
    dx, dy = target.x - x, target.y - y
    c, s = np.cos(heading), np.sin(heading)
    e_x, e_y = c * dx + s * dy, -s * dx + c * dy
    e_h = wrap(target.heading - heading)
    v = target.v * np.cos(e_h) + k_x * e_x
    w = target.heading_rate + k_y * target.v * e_y + k_h * np.sin(e_h)
    return float(v), float(w)


def allocate_wheels(drive: Drive, hubs: np.ndarray, axes: np.ndarray, radii: np.ndarray,
                    v: float, heading_rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Spin rates [rad/s] and steering angles [rad] of the contacts for ``(v, heading_rate)``.

    The hub of contact ``i`` at ``(x_i, y_i)`` in B moves at ``(v - w y_i, w x_i)``: a skid or
    differential drive spins each wheel at the forward part over its radius (a skid-steer
    turn then scrubs sideways: the physics decides how much of it happens), a steered drive
    turns each wheel into its hub's velocity (reversing the spin past 90 degrees). Spin is
    about each wheel's axis ``a_i``, positive rolling toward ``a_i x z``.
    """
    forward = np.stack([axes[:, 1], -axes[:, 0]], axis=1)  # a x z, horizontal
    forward /= np.linalg.norm(forward, axis=1, keepdims=True)
    hub_vx = v - heading_rate * hubs[:, 1]
    hub_vy = heading_rate * hubs[:, 0]
    if drive.kind != "steered":
        return (hub_vx * forward[:, 0] + hub_vy * forward[:, 1]) / radii, np.zeros(len(hubs))
    rim_heading = np.arctan2(forward[:, 1], forward[:, 0])
    angle = np.arctan2(hub_vy, hub_vx) - rim_heading
    angle = np.pi - np.mod(np.pi - angle, 2 * np.pi)
    speed = np.hypot(hub_vx, hub_vy)
    back = np.abs(angle) > np.pi / 2
    angle = np.where(back, angle - np.pi * np.sign(angle), angle)
    speed = np.where(back, -speed, speed)
    still = speed == 0
    return np.where(still, 0.0, speed / radii), np.where(still, 0.0, angle)
