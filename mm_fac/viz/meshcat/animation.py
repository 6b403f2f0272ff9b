"""Keyframes of the meshcat animation: interpolated states, frame times, poses of the clips."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from meshcat.animation import AnimationClip

from mm_fac.trajectory import Trajectory


def interp_states(trajectory: Trajectory, times: np.ndarray) -> dict[str, np.ndarray]:
    """Linear interpolation of the pose, arm angles and normal forces at ``times`` [s]."""
    t = trajectory.time
    out = {k: np.interp(times, t, getattr(trajectory, k))
           for k in ("x", "y", "z", "roll", "pitch")}
    out["heading"] = np.interp(times, t, np.unwrap(trajectory.heading))
    out["arm"] = np.stack([np.interp(times, t, a) for a in trajectory.arm_angles.T], axis=1) \
        if trajectory.arm_angles.shape[1] else np.zeros((len(times), 0))
    out["normal"] = np.stack([np.interp(times, t, n) for n in trajectory.normal.T], axis=1)
    return out


def frame_times(duration: float, fps: float) -> np.ndarray:
    """``j / fps`` for ``j = 0 .. floor(duration fps)``, plus ``duration`` if not on a frame."""
    n = int(np.floor(duration * fps + 1e-9))
    times = np.arange(n + 1) / fps
    if duration - times[-1] > 1e-9:
        times = np.append(times, duration)
    return times


def quat_xyzw(rotation: np.ndarray) -> list[float]:
    """Unit quaternion ``(x, y, z, w)`` of a rotation matrix (three.js order)."""
    return [float(c) for c in pin.Quaternion(np.asarray(rotation)).normalized().coeffs()]


def set_key(clip: AnimationClip, frame: float, position: Sequence[float],
             quaternion: Sequence[float], scale: Sequence[float] | None = None) -> None:
    """Key frame ``frame`` of ``clip``: position [m], quaternion (x, y, z, w), scale."""
    clip.set_property(frame, "position", "vector3", [float(p) for p in position])
    clip.set_property(frame, "quaternion", "quaternion", list(quaternion))
    if scale is not None:
        clip.set_property(frame, "scale", "vector3", [float(s) for s in scale])


def rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking the y axis (three.js cylinders) onto the unit ``direction``."""
    y = np.array([0.0, 1.0, 0.0])
    return pin.Quaternion.FromTwoVectors(y, np.asarray(direction, float)).toRotationMatrix()
