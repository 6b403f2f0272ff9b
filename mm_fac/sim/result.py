"""What a simulation recorded, its verdict, and its file (``SIM.npz``)."""

from __future__ import annotations

import json
import os
import pathlib
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from mm_fac.errors import InputError, TrajectoryFileError
from mm_fac.files import atomic_open

__all__ = ["STATUSES", "SimResult"]

STATUSES: Final[tuple[str, ...]] = ("completed", "tipped", "lost_contact", "diverged")
"""How a simulation ends: the trajectory executed to its end (and held); the chassis leaned
past the tip angle; fewer than three contacts stood on the ground for too long; the tracking
error grew past its limit or the physics blew up."""

_PER_STEP: Final = ("t", "x", "y", "z", "heading", "roll", "pitch", "v", "heading_rate",
                    "tracking_error", "heading_error", "reference_x", "reference_y")
_PER_WHEEL: Final = ("normal", "traction", "lateral", "tangential", "slip", "normal_raw")
_OTHER: Final = ("arm_angles", "reference_arm_angles", "in_contact")


@dataclass(frozen=True, eq=False)
class SimResult:
    """A trajectory executed in MuJoCo, one row per simulation step.

    Attributes
    ----------
    t : (S,) s, 0 where the trajectory starts (the settling before it is not recorded)
    x, y, z, heading, roll, pitch : (S,) the chassis pose (B's origin) [m, rad]
    v : (S,) the simulated speed along the chassis' forward axis [m/s]
    heading_rate : (S,) [rad/s]
    arm_angles, reference_arm_angles : (S, n_arm) simulated and asked [rad]
    normal : (S, n) each contact's normal force [N], summed over its MuJoCo contacts and
        averaged over ``filter_window``, in the robot's wheel order; ``normal_raw`` unfiltered
    traction, lateral : (S, n) filtered tangential force along the model's ``t_i`` and
        ``l_i`` (:mod:`mm_fac.physics.contact`) [N]
    tangential : (S, n) filtered size of the tangential force [N]
    slip : (S, n) speed of the contact point over the ground [m/s] (0 off the ground)
    in_contact : (S, n) bool, MuJoCo has a contact there
    tracking_error : (S,) distance from the reference position [m]
    heading_error : (S,) [rad]
    reference_x, reference_y : (S,) [m]
    status : str
        One of :data:`STATUSES`.
    message : str
        What happened, in one line.
    wheel_names : tuple of str
    summary : dict
        The numbers of :meth:`summary_dict` (also the JSON of ``mm-fac simulate``):
        ``slide_seconds`` per wheel, the time its contact point moved faster than
        ``slip_speed``; ``excess_slide_seconds``, faster than that beyond the sideways scrub
        ``|heading_rate| |x_i|`` a wheel fixed along the chassis needs to turn (0 for a
        steered drive).
    metadata : dict
        Settings, the trajectory's metadata, versions.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    heading: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    v: np.ndarray
    heading_rate: np.ndarray
    tracking_error: np.ndarray
    heading_error: np.ndarray
    reference_x: np.ndarray
    reference_y: np.ndarray
    normal: np.ndarray
    traction: np.ndarray
    lateral: np.ndarray
    tangential: np.ndarray
    slip: np.ndarray
    normal_raw: np.ndarray
    arm_angles: np.ndarray
    reference_arm_angles: np.ndarray
    in_contact: np.ndarray
    status: str
    message: str
    wheel_names: tuple[str, ...]
    summary: dict[str, Any] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """Whether the robot completed the trajectory with every contact on the ground."""
        return self.status == "completed" and not any(self.summary["lift_off_seconds"])

    def summary_dict(self) -> dict[str, Any]:
        """``status``, ``message`` and the numbers: JSON-ready."""
        return {"status": self.status, "message": self.message, **self.summary}

    def save(self, path: str | os.PathLike[str], overwrite: bool = False) -> pathlib.Path:
        """Write ``SIM.npz`` atomically (every array, metadata and summary as JSON)."""
        target = pathlib.Path(path)
        if target.suffix != ".npz":
            raise InputError(f"a simulation file ends in .npz, got {target}")
        if target.exists() and not overwrite:
            raise InputError(f"{target} exists; pass overwrite=True (CLI --overwrite) to "
                             "replace it")
        target.parent.mkdir(parents=True, exist_ok=True)
        meta = {"status": self.status, "message": self.message,
                "wheel_names": list(self.wheel_names), "summary": self.summary,
                "metadata": self.metadata}
        arrays = {name: getattr(self, name) for name in _PER_STEP + _PER_WHEEL + _OTHER}
        with atomic_open(target, "wb") as stream:
            np.savez_compressed(stream, sim_metadata=np.array(json.dumps(meta, sort_keys=True)),
                                **arrays)
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a file written by :meth:`save` (:class:`TrajectoryFileError` if it is not one)."""
        source = pathlib.Path(path)
        try:
            with np.load(source, allow_pickle=False) as data:
                meta = json.loads(str(data["sim_metadata"]))
                arrays = {name: np.array(data[name]) for name in _PER_STEP + _PER_WHEEL + _OTHER}
        except (OSError, ValueError, KeyError) as error:
            raise TrajectoryFileError(f"{source} is not a simulation file: "
                                      f"{str(error).splitlines()[0]}") from None
        return cls(**arrays, status=meta["status"], message=meta["message"],
                   wheel_names=tuple(meta["wheel_names"]), summary=meta["summary"],
                   metadata=meta["metadata"])
