"""Where a mission heads while the goal's ground is not yet seen: the best frontier point.

The rule (:func:`frontier_point`): among the grid nodes of the seen map where the robot could
stand on known ground, the one nearest the goal in a straight line (ties: nearest the robot).
A node qualifies when

- it is *interpolable* (no unknown cell within the spline's stencil,
  :attr:`mm_fac.ElevationMap.interpolable`) and at least ``clearance`` [m] from every unknown
  cell, ``clearance = reach + stencil + margin``: ``reach`` the farthest rest contact from the
  chassis centre [m], ``stencil = (DEGREE + 1) * spacing`` the spline's reach, ``margin`` a
  wheel radius and one cell: the chassis there in any heading has its wheels on known ground;
- at least ``clearance`` from the map's edge (the robot stays on the map);
- in the 8-connected region of interpolable cells the robot stands in (ground it can reach
  without crossing unknown ground, as :mod:`planners.algorithms.walls` reasons);
- farther than ``min_distance`` [m] from the robot (a point where it stands gives no progress).

The goal itself becomes the target once its ground is seen (:func:`goal_seen`): every grid
node within ``clearance`` of the goal has been looked at (whether or not there is ground).
"""

from __future__ import annotations

import math

import numpy as np

from mm_fac.robot.model import Robot
from mm_fac.world.elevation_map import ElevationMap

__all__ = ["clearance", "frontier_point", "goal_seen"]

EIGHT = np.ones((3, 3), bool)


def clearance(robot: Robot, spacing: float) -> float:
    """``reach + stencil + margin`` [m] (module docstring) for a map of ``spacing`` [m]."""
    contacts = np.asarray(robot.wheels.rest_contacts, dtype=float)
    reach = float(np.max(np.linalg.norm(contacts[:, :2], axis=1)))
    wheel = float(np.max(robot.wheels.radii, initial=0.0))
    return reach + (ElevationMap.DEGREE + 1) * spacing + wheel + spacing


def goal_seen(seen: np.ndarray, xs: np.ndarray, ys: np.ndarray, goal: tuple[float, float],
              radius: float) -> bool:
    """Whether every node of the ``seen`` mask within ``radius`` [m] of ``goal`` is seen."""
    near = np.hypot(xs[None, :] - goal[0], ys[:, None] - goal[1]) <= radius
    return bool(seen[near].all())


def frontier_point(seen_map: ElevationMap, robot: Robot, position: tuple[float, float],
                   goal: tuple[float, float], min_distance: float) -> tuple[float, float] | None:
    """The frontier point (x, y) [m] of the module's rule, or ``None`` if no node qualifies."""
    from scipy import ndimage

    ny, nx = seen_map.shape
    spacing = float(min(seen_map.spacing))
    xs = seen_map.origin[0] + np.arange(nx) * seen_map.spacing[0]
    ys = seen_map.origin[1] + np.arange(ny) * seen_map.spacing[1]
    need = clearance(robot, spacing)
    known = seen_map.known
    # distance [m] of every node to the nearest unknown cell (inf without any)
    if known.all():
        away = np.full(known.shape, np.inf)
    else:
        away = ndimage.distance_transform_edt(known, sampling=(seen_map.spacing[1],
                                                               seen_map.spacing[0]))
    gx, gy = np.meshgrid(xs, ys)
    edge = np.minimum.reduce([gx - xs[0], xs[-1] - gx, gy - ys[0], ys[-1] - gy])
    interpolable = seen_map.interpolable
    labels, _ = ndimage.label(interpolable, structure=EIGHT)
    col = int(np.clip(round((position[0] - xs[0]) / seen_map.spacing[0]), 0, nx - 1))
    row = int(np.clip(round((position[1] - ys[0]) / seen_map.spacing[1]), 0, ny - 1))
    here = labels[max(0, row - 2):row + 3, max(0, col - 2):col + 3]
    regions = set(np.unique(here)) - {0}
    if not regions:
        return None
    ok = (interpolable & (away >= need) & (edge >= need)
          & np.isin(labels, list(regions))
          & (np.hypot(gx - position[0], gy - position[1]) > min_distance))
    if not ok.any():
        return None
    to_goal = np.hypot(gx - goal[0], gy - goal[1])
    to_robot = np.hypot(gx - position[0], gy - position[1])
    score = np.where(ok, to_goal + 1e-6 * to_robot, np.inf)
    k = int(np.argmin(score))
    r, c = divmod(k, nx)
    if not math.isfinite(float(score.flat[k])):
        return None
    return float(xs[c]), float(ys[r])
