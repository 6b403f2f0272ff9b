"""The planner's state of the robot: horizontal pose, base speeds, arm angles and rates."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mm_fac.errors import InputError


def _vector(name: str, value: object) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {value!r}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class State:
    """State of the base (paper eq. 16 with the unicycle of mm_fac.conventions) and of the arm.

    Attributes
    ----------
    x, y : float
        Chassis CoM horizontal position in W [m].
    heading : float
        Heading [rad], counter-clockwise from W's x axis.
    v : float
        Speed along the chassis forward axis [m/s] (eq. 34).
    heading_rate : float
        d(heading)/dt [rad/s].
    arm_angles, arm_rates : np.ndarray
        Arm joint angles [rad] and rates [rad/s], shape ``(n_arm,)`` (empty for a bare base).
    """

    x: float
    y: float
    heading: float
    v: float = 0.0
    heading_rate: float = 0.0
    arm_angles: np.ndarray = field(default_factory=lambda: _vector("arm_angles", []))
    arm_rates: np.ndarray = field(default_factory=lambda: _vector("arm_rates", []))

    def __post_init__(self) -> None:
        for name in ("x", "y", "heading", "v", "heading_rate"):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise InputError(f"{name} must be a number, got {value!r}") from None
            if not np.isfinite(number):
                raise InputError(f"{name} must be finite, got {value!r}")
            object.__setattr__(self, name, number)
        angles = _vector("arm_angles", self.arm_angles)
        rates = _vector("arm_rates", self.arm_rates)
        if rates.size == 0 and angles.size:
            rates = _vector("arm_rates", np.zeros(angles.size))
        if rates.size != angles.size:
            raise InputError(
                f"arm_rates has {rates.size} entries but arm_angles has {angles.size}")
        object.__setattr__(self, "arm_angles", angles)
        object.__setattr__(self, "arm_rates", rates)

    @property
    def n_arm(self) -> int:
        """Number of arm joints."""
        return int(self.arm_angles.size)

    def replace(self, **changes: object) -> State:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, State):
            return NotImplemented
        return (
            (self.x, self.y, self.heading, self.v, self.heading_rate)
            == (other.x, other.y, other.heading, other.v, other.heading_rate)
            and np.array_equal(self.arm_angles, other.arm_angles)
            and np.array_equal(self.arm_rates, other.arm_rates)
        )

    __hash__ = None  # type: ignore[assignment]
