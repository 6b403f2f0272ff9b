"""What a simulation is run with: time step, compliance, servos, thresholds of its verdicts."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from mm_fac.conventions import DEFAULT_RHO
from mm_fac.errors import InputError

__all__ = ["SimSettings"]


@dataclass(frozen=True)
class SimSettings:
    """Settings of :func:`mm_fac.sim.simulate` (all SI).

    Attributes
    ----------
    timestep : float
        MuJoCo's step [s] (2 ms or less: a prototype's springs went unstable above).
    settle : float
        Time [s] the robot stands at the start, servos holding, before the trajectory begins
        (dropped from just above the ground, the springs take their load; on ground twisted
        more than they reach it rocks onto three wheels); not recorded, not judged.
    hold : float
        Time [s] the last state is held after the trajectory's end.
    rho : float
        Friction coefficient of every wheel-ground contact (the contact model's).
    impratio : float
        MuJoCo's ratio of frictional to normal constraint impedance: above 1 a static
        contact creeps less under a tangential load (1 let a parked robot creep 1 cm in 1.5 s
        on a 10 deg plane).
    static_sag : float or None
        ``None``: each contact's spring is the robot's (``Wheels.stiffness``, from its
        description: the compliant contact model's springs too). A number [m]: instead, every
        spring sags this much under an equal share of the weight (to try another suspension).
    damping_ratio : float
        Damping of each spring relative to critical for an equal share of the mass.
    suspension_travel : float
        Least travel of each spring either way [m]; a soft one travels three times its static
        sag.
    wheel_mass_fraction : float
        Mass of each wheel ball as a fraction of the chassis' (taken out of the chassis: the
        totals are the robot's).
    point_ball_radius : float
        Radius [m] of the ball that stands for a point contact (its bottom at the point).
    caster_damping : float
        Damping of a caster's ball joint [N m s/rad].
    servo_lag : float
        A wheel's servo integrates its commanded spin rate and holds the wheel on that angle
        (MuJoCo's ``intvelocity``: a velocity servo that does not creep under a steady load);
        it reaches its torque limit (3 rho times an equal share of the weight times the
        radius) when the rim lags this far [m] behind.
    servo_damping : float
        Its damping over its stiffness [s].
    steer_gain : float
        Position gain of a steering servo [N m/rad].
    track_gains : tuple of float
        ``(k_x [1/s], k_y [1/m^2 ... rad/(m s)], k_heading [1/s])`` of the unicycle tracking law.
    arm_frequency : float
        Bandwidth [Hz] of the arm's computed-torque servos.
    filter_window : float
        Width [s] of the moving average over the contact forces (single steps chatter).
    lift_off_fraction : float
        A contact whose filtered normal force is below this fraction of an equal share of the
        weight has lifted off.
    slip_speed : float
        A contact slides when its contact point moves over the ground faster than this [m/s].
    tip_angle_deg : float
        The robot has tipped when the chassis' z axis leans more than this from the ground's
        normal [deg].
    lost_contact_seconds : float
        The robot has lost contact when fewer than 3 contacts have stood on the ground for
        this long [s].
    divergence_error : float
        The tracking has diverged when the position error exceeds this [m].
    predict_every : float
        Interval [s] between the simulated states at which the contact models predict the
        normal forces (``normal_rms_error``).
    heightfield_cell : float
        Sample spacing of the terrain's heightfield [m].
    margin : float
        The heightfield covers the trajectory's extent plus this much on every side [m].
    """

    timestep: float = 0.002
    settle: float = 1.0
    hold: float = 0.0
    rho: float = DEFAULT_RHO
    impratio: float = 10.0
    static_sag: float | None = None
    damping_ratio: float = 0.7
    suspension_travel: float = 0.08
    wheel_mass_fraction: float = 0.01
    point_ball_radius: float = 0.03
    caster_damping: float = 0.01
    servo_lag: float = 0.005
    servo_damping: float = 0.02
    steer_gain: float = 200.0
    track_gains: tuple[float, float, float] = (2.0, 4.0, 3.0)
    arm_frequency: float = 8.0
    filter_window: float = 0.02
    lift_off_fraction: float = 0.02
    slip_speed: float = 0.05
    tip_angle_deg: float = 45.0
    lost_contact_seconds: float = 0.2
    divergence_error: float = 1.0
    predict_every: float = 0.1
    heightfield_cell: float = 0.05
    margin: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name == "static_sag":
                continue
            values = value if isinstance(value, tuple) else (value,)
            if any(isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v)
                   or v < 0 for v in values):
                raise InputError(f"simulation setting {f.name} must be a finite number >= 0, "
                                 f"got {value!r}")
        if not 0 < self.timestep <= 0.01:
            raise InputError(f"timestep must be in (0, 0.01] s, got {self.timestep!r}")
        if len(self.track_gains) != 3:
            raise InputError(f"track_gains are (k_x, k_y, k_heading), got {self.track_gains!r}")
        for name in ("static_sag", "heightfield_cell", "point_ball_radius", "filter_window",
                     "predict_every"):
            if getattr(self, name) is not None and getattr(self, name) <= 0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)!r}")

    def replace_hold(self, hold: float) -> SimSettings:
        """A copy with another :attr:`hold` [s]."""
        return replace(self, hold=hold)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (``SimSettings(**d)`` rebuilds it, ``track_gains`` as a tuple)."""
        out = asdict(self)
        out["track_gains"] = list(self.track_gains)
        return out
