"""Recording a trajectory: forces, FAC and the stability margins at each state, with metadata.

Normalised FAC divides by the FAC of the same robot at rest on flat ground, arm at home, with
the same grid, contact model and friction (:func:`mm_fac.stability.map.flat_ground_fac`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac.fac import AccelerationGrid
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel, as_contact_model
from mm_fac.robot.model import Robot
from mm_fac.stability.map import (
    StabilityMap,
    fac_is_exact,
    flat_ground_fac,
    flat_ground_tipover,
    stability_map,
)
from mm_fac.trajectory import Trajectory, TrajectoryInfo
from mm_fac.version import __version__
from mm_fac.world.spec import spec_or_none
from mm_fac.world.terrain import Terrain

__all__ = ["record_trajectory"]


def record_trajectory(
    robot: Robot, terrain: Terrain, states: Sequence[State], controls: np.ndarray,
    times: np.ndarray, grid: AccelerationGrid, contact: ContactModel | str | None = None,
    metadata: dict[str, Any] | None = None, maps: Sequence[StabilityMap] | None = None,
    counts: Sequence[int] | None = None,
) -> Trajectory:
    """A :class:`Trajectory` of ``states`` with ``controls`` (row k applied at state k).

    Forces, FAC, the tip-over margin (force angle) and the static and energy stability margins
    (:mod:`mm_fac.physics.margins`) are evaluated at each state with its control; FAC is
    exact within the counter's budget, else the estimate's rounded count
    (:meth:`~mm_fac.stability.map.StabilityMap.fac_or_estimate`; ``metadata["fac_exact"]``
    tells which). ``maps``/``counts`` already computed by a planner can be passed to avoid
    recomputation. ``contact``: a :class:`~mm_fac.physics.contact.ContactModel`, a model
    name (the default friction) or ``None`` (``ContactModel()``), made a model once here.
    The metadata records what rebuilds the robot, terrain, contact model and grid
    (:class:`~mm_fac.trajectory.TrajectoryInfo`), then ``metadata``.
    """
    contact = as_contact_model(contact)
    controls = np.asarray(controls, dtype=float)
    rows: dict[str, list[Any]] = {k: [] for k in (
        "z", "roll", "pitch", "fac", "tipover_margin", "ssm", "nesm", "tipping_energy", "normal",
        "traction", "lateral", "residual")}
    for k, state in enumerate(states):
        smap = maps[k] if maps is not None else stability_map(robot, terrain, state, contact)
        u = controls[k]
        pose = smap.motion.posture
        rows["z"].append(float(pose.z))
        rows["roll"].append(float(pose.roll))
        rows["pitch"].append(float(pose.pitch))
        rows["fac"].append(counts[k] if counts is not None else smap.fac_or_estimate(grid))
        rows["tipover_margin"].append(smap.tipover_margin(u))
        rows["ssm"].append(smap.ssm(u))
        rows["nesm"].append(smap.nesm(u))  # tipping energy: |f_r| NESM, the same edges
        rows["tipping_energy"].append(float(np.linalg.norm(smap.net_force(u))) * rows["nesm"][-1])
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
    meta["fac_exact"] = fac_is_exact(grid)  # else estimated (more than two free arm joints)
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
        tipover_margin=rows["tipover_margin"], ssm=rows["ssm"], nesm=rows["nesm"],
        tipping_energy=rows["tipping_energy"], normal=rows["normal"],
        traction=rows["traction"], lateral=rows["lateral"], residual=rows["residual"],
        metadata=meta,
    )
