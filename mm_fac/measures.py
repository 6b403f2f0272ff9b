"""What is measured at a state: FAC (raw and normalised) and the tip-over margin; recording.

Normalised FAC divides by the FAC of the same robot at rest on flat ground, arm at home
(``mm_fac.conventions``), with the same grid, contact model and friction; the tip-over margin is
normalised likewise by its flat-ground value at rest.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from mm_fac import __version__, fac
from mm_fac.contact import ContactModel, as_contact_model
from mm_fac.fac import AccelerationGrid
from mm_fac.robot import Robot
from mm_fac.stability import StabilityMap, stability_map
from mm_fac.state import State
from mm_fac.terrain import Plane, Terrain, spec_or_none
from mm_fac.trajectory import Trajectory, TrajectoryInfo


def default_grid(robot: Robot, points: int = 100) -> AccelerationGrid:
    """The FAC grid of ``robot``: 2-D ``(vdot, heading_accel)``, plus one axis per free joint.

    Bounds (``mm_fac.conventions``): ``vdot`` in [-5, 5] m/s^2, ``heading_accel`` and each arm
    joint in [-20, 20] rad/s^2, ``points`` values per axis.
    """
    if robot.has_arm:
        return AccelerationGrid.with_arm(points=points, n_arm=robot.n_arm)
    return AccelerationGrid.base(points=points)


def state_fac(smap: StabilityMap, grid: AccelerationGrid, method: str = "fast") -> int:
    """FAC of a state: grid controls with ``G u <= h`` (eq. 33)."""
    return fac.count(smap.G, smap.h, grid, method=method)


def _flat_reference(robot: Robot, grid: AccelerationGrid, contact: ContactModel
                    ) -> tuple[int, float]:
    return _flat_reference_of(robot.reference_robot, grid, contact)


@lru_cache(maxsize=64)
def _flat_reference_of(robot: Robot, grid: AccelerationGrid, contact: ContactModel
                       ) -> tuple[int, float]:
    rest = State(0.0, 0.0, 0.0, arm_angles=robot.arm_home)
    smap = stability_map(robot, Plane(0.0), rest, contact)
    return state_fac(smap, grid), smap.tipover_margin(np.zeros(smap.n_controls))


def flat_ground_fac(robot: Robot, grid: AccelerationGrid,
                    contact: ContactModel | str | None = None) -> int:
    """FAC at rest on flat ground, arm at home (a locked arm: held at home): the normaliser."""
    return _flat_reference(robot, grid, as_contact_model(contact))[0]


def flat_ground_tipover(robot: Robot, grid: AccelerationGrid,
                        contact: ContactModel | str | None = None) -> float:
    """Tip-over margin at rest on flat ground, arm at home [N rad]: its normaliser."""
    return _flat_reference(robot, grid, as_contact_model(contact))[1]


def normalized_fac(count: int, robot: Robot, grid: AccelerationGrid,
                   contact: ContactModel | str | None = None) -> float:
    """``count`` / flat-ground FAC (0 if the flat-ground FAC is 0)."""
    reference = flat_ground_fac(robot, grid, contact)
    return count / reference if reference else 0.0


def record_trajectory(
    robot: Robot, terrain: Terrain, states: Sequence[State], controls: np.ndarray,
    times: np.ndarray, grid: AccelerationGrid, contact: ContactModel | str | None = None,
    metadata: dict[str, Any] | None = None, maps: Sequence[StabilityMap] | None = None,
    counts: Sequence[int] | None = None,
) -> Trajectory:
    """A :class:`Trajectory` of ``states`` with ``controls`` (row k applied at state k).

    Forces, FAC and the tip-over margin are evaluated at each state with its control;
    ``maps``/``counts`` already computed by a planner can be passed to avoid recomputation.
    The metadata records what rebuilds the robot, terrain, contact model and grid
    (:class:`~mm_fac.trajectory.TrajectoryInfo`), then ``metadata``.
    """
    contact = as_contact_model(contact)
    controls = np.asarray(controls, dtype=float)
    rows: dict[str, list[Any]] = {k: [] for k in (
        "z", "roll", "pitch", "fac", "tipover_margin", "normal", "traction", "lateral",
        "residual")}
    for k, state in enumerate(states):
        smap = maps[k] if maps is not None else stability_map(robot, terrain, state, contact)
        u = controls[k]
        pose = smap.motion.posture
        rows["z"].append(float(pose.z))
        rows["roll"].append(float(pose.roll))
        rows["pitch"].append(float(pose.pitch))
        rows["fac"].append(counts[k] if counts is not None else state_fac(smap, grid))
        rows["tipover_margin"].append(smap.tipover_margin(u))
        rows["normal"].append(smap.forces.normal(u))
        rows["traction"].append(smap.forces.traction(u))
        rows["lateral"].append(smap.forces.lateral(u))
        rows["residual"].append(smap.forces.residual(u))
    reference = flat_ground_fac(robot, grid, contact)
    fac_arr = np.array(rows["fac"], dtype=np.int64)
    info = TrajectoryInfo(robot=robot.spec, robot_name=robot.name, n_arm=robot.n_arm,
                          terrain=spec_or_none(terrain), contact=contact,
                          grid=grid, flat_ground_fac=reference,
                          flat_ground_tipover=flat_ground_tipover(robot, grid, contact))
    meta = info.as_metadata()
    meta["mm_fac_version"] = __version__
    meta.update(metadata or {})
    n = len(states)
    n_arm = robot.n_arm
    return Trajectory(
        time=np.asarray(times, dtype=float),
        x=[s.x for s in states], y=[s.y for s in states], z=rows["z"],
        heading=[s.heading for s in states], roll=rows["roll"], pitch=rows["pitch"],
        v=[s.v for s in states], heading_rate=[s.heading_rate for s in states],
        arm_angles=np.array([s.arm_angles for s in states]).reshape(n, n_arm),
        arm_rates=np.array([s.arm_rates for s in states]).reshape(n, n_arm),
        controls=controls, fac=fac_arr,
        normalized_fac=fac_arr / reference if reference else np.zeros(n),
        tipover_margin=rows["tipover_margin"], normal=rows["normal"],
        traction=rows["traction"], lateral=rows["lateral"], residual=rows["residual"],
        metadata=meta,
    )
