"""What is measured at a state: FAC (raw and normalised) and the tip-over margin; recording.

Normalised FAC divides by the FAC of the same robot at rest on flat ground, arm at home
(see mm_fac.conventions), with the same grid, contact model, friction and arm mode; the
tip-over margin is normalised likewise by its flat-ground value at rest.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from mm_fac import __version__, fac
from mm_fac.contact import DEFAULT_RCOND, DEFAULT_RHO
from mm_fac.errors import TerrainError
from mm_fac.fac import AccelerationGrid
from mm_fac.robot import Robot
from mm_fac.stability import StabilityMap, stability_map, stability_maps
from mm_fac.state import State
from mm_fac.terrain import Plane, Terrain
from mm_fac.trajectory import Trajectory


@dataclass(frozen=True)
class Settings:
    """How stability is evaluated: contact model, friction, pseudo-inverse cut-off, arm mode."""

    contact_model: str = "paper"
    rho: float = DEFAULT_RHO
    rcond: float = DEFAULT_RCOND
    arm_mode: str = "free"

    def map(self, robot: Robot, terrain: Terrain, state: State) -> StabilityMap:
        """The stability map of ``state`` under these settings."""
        return stability_map(robot, terrain, state, self.contact_model, self.rho, self.rcond,
                             self.arm_mode)

    def maps(self, robot: Robot, terrain: Terrain, states: Sequence[State]
             ) -> list[StabilityMap]:
        """Stability maps of many states (one batched posture solve)."""
        return stability_maps(robot, terrain, states, self.contact_model, self.rho, self.rcond,
                              self.arm_mode)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"contact_model": self.contact_model, "rho": self.rho, "rcond": self.rcond,
                "arm_mode": self.arm_mode}


def default_grid(robot: Robot, arm_mode: str = "free", points: int = 100) -> AccelerationGrid:
    """The grid of mm_fac.conventions: 2D for a base or locked arm, 2 + n_arm for a free arm."""
    if robot.has_arm and arm_mode == "free":
        return AccelerationGrid.with_arm(points=points, n_arm=robot.n_arm)
    return AccelerationGrid.base(points=points)


def state_fac(smap: StabilityMap, grid: AccelerationGrid, method: str = "fast") -> int:
    """FAC of a state: grid controls with ``G u <= h`` (eq. 33)."""
    return fac.count(smap.G, smap.h, grid, method=method)


@lru_cache(maxsize=64)
def _flat_reference(robot: Robot, grid: AccelerationGrid, settings: Settings
                    ) -> tuple[int, float]:
    rest = State(0.0, 0.0, 0.0, arm_angles=robot.arm_home)
    smap = settings.map(robot, Plane(0.0), rest)
    return state_fac(smap, grid), smap.tipover_margin(np.zeros(smap.n_controls))


def flat_ground_fac(robot: Robot, grid: AccelerationGrid, settings: Settings) -> int:
    """FAC at rest on flat ground, arm at home: the normaliser of FAC."""
    return _flat_reference(robot, grid, settings)[0]


def flat_ground_tipover(robot: Robot, grid: AccelerationGrid, settings: Settings) -> float:
    """Tip-over margin at rest on flat ground, arm at home [N rad]: its normaliser."""
    return _flat_reference(robot, grid, settings)[1]


def normalized_fac(count: int, robot: Robot, grid: AccelerationGrid,
                   settings: Settings) -> float:
    """``count`` / flat-ground FAC (0 if the flat-ground FAC is 0)."""
    reference = flat_ground_fac(robot, grid, settings)
    return count / reference if reference else 0.0


def record_trajectory(
    robot: Robot, terrain: Terrain, states: Sequence[State], controls: np.ndarray,
    times: np.ndarray, grid: AccelerationGrid, settings: Settings,
    metadata: dict[str, Any] | None = None, maps: Sequence[StabilityMap] | None = None,
    counts: Sequence[int] | None = None,
) -> Trajectory:
    """A :class:`Trajectory` of ``states`` with ``controls`` (row k applied at state k).

    Forces, FAC and the tip-over margin are evaluated at each state with its control;
    ``maps``/``counts`` already computed by a planner can be passed to avoid recomputation.
    """
    controls = np.asarray(controls, dtype=float)
    rows: dict[str, list[Any]] = {k: [] for k in (
        "z", "roll", "pitch", "fac", "tipover_margin", "normal", "traction", "lateral",
        "residual")}
    for k, state in enumerate(states):
        smap = maps[k] if maps is not None else settings.map(robot, terrain, state)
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
    reference = flat_ground_fac(robot, grid, settings)
    fac_arr = np.array(rows["fac"], dtype=np.int64)
    meta = {
        "robot": robot.name,
        "n_arm": robot.n_arm,
        "terrain": _terrain_spec(terrain),
        "settings": settings.as_dict(),
        "grid": {"lower": list(grid.lower), "upper": list(grid.upper),
                 "points": list(grid.points), "names": list(grid.names)},
        "flat_ground_fac": reference,
        "flat_ground_tipover": flat_ground_tipover(robot, grid, settings),
        "mm_fac_version": __version__,
    }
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


def _terrain_spec(terrain: Terrain) -> str | None:
    try:
        return terrain.spec
    except TerrainError:  # in-memory maps have no spec; recorded as None
        return None
