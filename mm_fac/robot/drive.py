"""How a base drives: its drive type and the speed limits that follow from it.

The base moves as a unicycle (mm_fac.conventions): forward speed ``v`` [m/s] along B's x and
``heading_rate`` [rad/s]. The drive decides which ``(v, heading_rate)`` its wheels can give:

- ``"skid"``: skid steer (a Husky): the left and right wheels roll at ``v -+ heading_rate b / 2``
  (``b`` the track [m]); a turn scrubs the wheels sideways;
- ``"differential"``: two driven wheels at track ``b`` and passive casters (a TIAGo): the same
  wheel speeds, the casters follow;
- ``"steered"``: every wheel steers (a swerve or Ackermann-free all-wheel-steer base): the
  wheel speeds do not couple ``v`` and ``heading_rate``; each is limited on its own.

Every limit is optional and says where it came from (``sources``): the URDF's wheel joint
velocity limits times the wheel radius, or the robot description file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import numpy as np

from mm_fac.errors import InputError

__all__ = ["DRIVES", "Drive"]

DRIVES: Final[tuple[str, ...]] = ("skid", "differential", "steered")
"""Drive types: skid steer, differential with casters, all-wheel steered."""


def _limit(name: str, value: float | None) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool):
        raise InputError(f"drive limit {name} must be a number, got {value!r}")
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"drive limit {name} must be a finite number > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class Drive:
    """A base's drive type and limits.

    Attributes
    ----------
    kind : str
        One of :data:`DRIVES`.
    track : float or None
        Distance between the left and right driven wheels [m] (skid, differential).
    max_wheel_speed : float or None
        Largest rim speed of a driven wheel [m/s].
    max_speed : float or None
        Largest ``|v|`` [m/s] the description allows (on top of the wheel speeds).
    max_heading_rate : float or None
        Largest ``|heading_rate|`` [rad/s] the description allows.
    max_reverse_speed : float or None
        Largest backward speed ``-v`` [m/s] when it is lower than :attr:`max_speed` (TIAGo's
        base backs at 0.2 m/s at most).
    reverse : bool
        Whether the base drives backwards (``v < 0``); real wheeled bases do.
    sources : dict of str to str
        Where each limit came from, e.g. ``{"max_wheel_speed": "URDF wheel joint velocity
        limit 6.06 rad/s x radius 0.1651 m"}``.
    """

    kind: str = "skid"
    track: float | None = None
    max_wheel_speed: float | None = None
    max_speed: float | None = None
    max_heading_rate: float | None = None
    max_reverse_speed: float | None = None
    reverse: bool = True
    sources: dict[str, str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in DRIVES:
            raise InputError(f"drive type must be one of {list(DRIVES)}, got {self.kind!r}")
        for name in ("track", "max_wheel_speed", "max_speed", "max_heading_rate",
                     "max_reverse_speed"):
            object.__setattr__(self, name, _limit(name, getattr(self, name)))
        if not isinstance(self.reverse, bool):
            raise InputError(f"drive reverse must be true or false, got {self.reverse!r}")
        if self.kind != "steered" and self.max_wheel_speed is not None and self.track is None:
            raise InputError(f"a {self.kind} drive with a wheel speed limit needs its track")

    @property
    def couples_turning(self) -> bool:
        """Whether turning slows the wheels on one side (skid and differential drives)."""
        return self.kind != "steered"

    def speed_rows(self) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        """The limits as rows ``G (v, heading_rate) <= h``, and their names.

        Skid and differential: ``|v| + |heading_rate| b / 2 <= max_wheel_speed`` (four rows:
        each side's wheel speed, both signs); every drive: ``|v| <= max_speed``,
        ``|heading_rate| <= max_heading_rate``; ``-v <= max_reverse_speed``; ``v >= 0``
        without reverse. Empty without
        limits.
        """
        rows: list[tuple[float, float]] = []
        bounds: list[float] = []
        names: list[str] = []
        if self.max_wheel_speed is not None:
            if self.couples_turning:
                assert self.track is not None
                half = 0.5 * self.track
                for side, sign in (("left", -1.0), ("right", 1.0)):
                    for direction in (1.0, -1.0):
                        rows.append((direction, direction * sign * half))
                        bounds.append(self.max_wheel_speed)
                        names.append(f"{side} wheel speed {'+' if direction > 0 else '-'} "
                                     "<= max_wheel_speed")
            else:
                rows += [(1.0, 0.0), (-1.0, 0.0)]
                bounds += [self.max_wheel_speed] * 2
                names += ["v <= max_wheel_speed", "-v <= max_wheel_speed"]
        if self.max_speed is not None:
            rows += [(1.0, 0.0), (-1.0, 0.0)]
            bounds += [self.max_speed] * 2
            names += ["v <= max_speed", "-v <= max_speed"]
        if self.max_reverse_speed is not None and self.reverse:
            rows.append((-1.0, 0.0))
            bounds.append(self.max_reverse_speed)
            names.append("-v <= max_reverse_speed")
        if self.max_heading_rate is not None:
            rows += [(0.0, 1.0), (0.0, -1.0)]
            bounds += [self.max_heading_rate] * 2
            names += ["heading_rate <= max", "-heading_rate <= max"]
        if not self.reverse:
            rows.append((-1.0, 0.0))
            bounds.append(0.0)
            names.append("v >= 0 (no reverse)")
        return (np.array(rows, dtype=float).reshape(-1, 2), np.array(bounds, dtype=float),
                tuple(names))

    def admits(self, v: np.ndarray | float, heading_rate: np.ndarray | float,
               tolerance: float = 1e-9) -> np.ndarray:
        """Whether each ``(v, heading_rate)`` [m/s, rad/s] is within the limits (bool array)."""
        g, h, _ = self.speed_rows()
        pairs = np.stack(np.broadcast_arrays(np.asarray(v, float), np.asarray(heading_rate,
                                                                              float)), -1)
        return np.all(pairs @ g.T <= h + tolerance, axis=-1)

    def wheel_speeds(self, v: float, heading_rate: float) -> tuple[float, float]:
        """Left and right rim speeds [m/s] of a skid or differential drive."""
        if not self.couples_turning or self.track is None:
            raise InputError(f"a {self.kind} drive without a track has no left/right speeds")
        half = 0.5 * self.track
        return v - heading_rate * half, v + heading_rate * half

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form (``Drive(**d)`` rebuilds it)."""
        return {"kind": self.kind, "track": self.track, "max_wheel_speed": self.max_wheel_speed,
                "max_speed": self.max_speed, "max_heading_rate": self.max_heading_rate,
                "max_reverse_speed": self.max_reverse_speed, "reverse": self.reverse,
                "sources": dict(self.sources)}
