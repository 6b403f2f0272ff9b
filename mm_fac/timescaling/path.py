r"""Path splines through a planned trajectory and their samples along ``s``.

**Path.** The planned states are interpolated by cubic splines in a path parameter ``s``
(:class:`PathSpline`): ``(x, y, heading, arm angles)(s)``, the posture following from the
terrain. ``s`` is the cumulative generalised arc length of the planned states (default;
``ds^2 = dx^2 + dy^2 + l^2 (dheading^2 + |dphi|^2)``) or the planned time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from mm_fac.errors import InputError
from mm_fac.motion import posture
from mm_fac.motion.state import State
from mm_fac.robot.wheels import Wheels
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain

PARAMETERS = ("arclength", "time")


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

    def sample(self, terrain: Terrain, wheels: Wheels | np.ndarray,
               s: np.ndarray) -> PathSamples:
        """Path values and derivatives at ``s``, with ``v_s, v_s'`` from the exact posture.

        ``wheels``: the robot's :class:`~mm_fac.robot.wheels.Wheels`, or (n, 3) point
        contacts in B [m].
        """
        s = np.asarray(s, dtype=float)
        q, dq, ddq = (self.spline(s, nu) for nu in (0, 1, 2))
        x, y, heading = q[:, 0], q[:, 1], q[:, 2]
        xs, ys, hs = dq[:, 0], dq[:, 1], dq[:, 2]
        xss, yss, hss = ddq[:, 0], ddq[:, 1], ddq[:, 2]
        ch, sh = np.cos(heading), np.sin(heading)
        w = xs * ch + ys * sh  # horizontal speed along the heading, per unit s
        lateral = -xs * sh + ys * ch
        w_s = xss * ch + yss * sh + hs * lateral
        derivs = posture.derivatives(terrain, wheels, x, y, heading)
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
        bad = ~(np.all(np.isfinite(velocity), axis=1) & np.all(np.isfinite(accel), axis=1)
                & np.all(np.isfinite(q), axis=1))
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"the path's derivatives are not finite at {int(bad.sum())} sample(s), first at "
                f"s = {s[k]:.6g} (sample {k}: pitch = {pitch[k]:.4g} rad, "
                f"velocity = {velocity[k].tolist()}, accel = {accel[k].tolist()})")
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
