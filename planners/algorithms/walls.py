"""Unknown ground walling off the goal: proved before the search spends its budget.

On an elevation map with unknown (NaN) cells a wheel can only stand on an *interpolable* cell
(:attr:`mm_fac.world.elevation_map.ElevationMap.interpolable`: no unknown cell within the
spline's stencil). As the robot drives, each wheel's contact moves continuously, so it stays
within one 8-connected region of interpolable cells (a continuous curve crossing from one
cell to another passes through edge- or corner-adjacent cells). If no cell of that region lies
within ``reach + goal_radius + margin`` [m] of the goal, ``reach`` the farthest rest contact
from the chassis centre and ``margin`` a wheel radius and two cells (rim contacts move round
the rim; the cell grid is coarse), that wheel cannot be there when the chassis is in the goal
region: no path exists, whatever the budget. The test is exact on the map's cells (one
labelling, no posture), conservative in the robot's shape: it never calls a reachable goal
walled off; a goal walled off by ground the robot cannot stand on for other reasons (too
steep, FAC 0) is left to the search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.robot.model import Robot
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Terrain

__all__ = ["Wall", "check_goal_ground", "walled_off"]

EIGHT = np.ones((3, 3), bool)
"""8-connectivity of cells."""


@dataclass(frozen=True)
class Wall:
    """Unknown ground between the start and the goal.

    Attributes
    ----------
    unknown_cells : int
        Unknown cells of the map within a stencil (6 cells) of the start's region of
        interpolable ground: the wall round it.
    message : str
        One line for the plan's ``metadata["message"]``.
    """

    unknown_cells: int
    message: str


def walled_off(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
               goal_radius: float) -> Wall | None:
    """The :class:`Wall` if unknown ground walls the goal off from the start, else ``None``.

    ``None`` too for a terrain other than an elevation map with unknown cells. See the
    module for the test; a wheel's region is any region within ``margin`` of its rest
    contact at the start (the tilt and the rim move the contact by at most that).
    """
    if not isinstance(terrain, ElevationMap) or terrain.known.all():
        return None
    from scipy import ndimage

    labels, _ = ndimage.label(terrain.interpolable, structure=EIGHT)
    contacts = np.asarray(robot.wheels.rest_contacts, dtype=float)
    offsets = contacts[:, :2]
    cell = math.hypot(*terrain.spacing)
    # a tilted chassis moves a contact horizontally by at most its depth below B, a rim
    # contact round the rim by at most its radius; plus two cells of grid
    margin = float(np.max(np.abs(contacts[:, 2]))
                   + np.max(robot.wheels.radii, initial=0.0)) + 2.0 * cell
    c, s = math.cos(start.heading), math.sin(start.heading)
    wheels = np.array([start.x, start.y]) + offsets @ np.array([[c, s], [-s, c]])
    xs = terrain.origin[0] + np.arange(terrain.shape[1]) * terrain.spacing[0]
    ys = terrain.origin[1] + np.arange(terrain.shape[0]) * terrain.spacing[1]

    def disk(x: float, y: float, radius: float) -> set[int]:
        """Labels of the cells some point of which lies within ``radius`` [m] of ``(x, y)``.

        Looked for in the disk's bounding box only: the disk's cost, not the map's.
        """
        r = radius + cell
        cols = slice(*(int(np.searchsorted(xs, v, side)) for v, side in ((x - r, "left"),
                                                                          (x + r, "right"))))
        rows = slice(*(int(np.searchsorted(ys, v, side)) for v, side in ((y - r, "left"),
                                                                          (y + r, "right"))))
        inside = np.hypot(xs[None, cols] - x, ys[rows, None] - y) <= r
        return set(np.unique(labels[rows, cols][inside]).tolist())

    reach = float(np.max(np.linalg.norm(offsets, axis=1)))
    near = disk(goal[0], goal[1], reach + goal_radius + margin)
    for x, y in wheels:
        regions = disk(float(x), float(y), margin) - {0}
        if not regions or regions & near:
            continue
        inside = np.isin(labels, list(regions))
        around = ndimage.binary_dilation(inside, structure=EIGHT,
                                         iterations=2 * (ElevationMap.DEGREE + 1) + 1)
        unknown = int((around & ~terrain.known).sum())
        return Wall(unknown, f"the goal ({goal[0]:.3g}, {goal[1]:.3g}) m is walled off by "
                             f"unknown ground: no known ground connects the start's wheels to "
                             f"it ({unknown} unknown cells in the wall between them)")
    return None


def check_goal_ground(terrain: Terrain, goal: tuple[float, float]) -> None:
    """Raise :class:`InputError` if ``goal`` (x, y) [m] stands on an unknown cell of a map."""
    if not isinstance(terrain, ElevationMap) or terrain.known.all():
        return
    rows, cols = _nearest_nodes(terrain, np.array([goal], dtype=float))
    cell = (int(rows[0]), int(cols[0]))
    if not terrain.known[cell]:
        raise InputError(f"the goal ({goal[0]:.4g}, {goal[1]:.4g}) m stands on unknown ground: "
                         f"the map's cell (row, col) = {cell} is unknown (NaN); move the goal "
                         "onto known ground, or fill the hole (dem:PATH,fill=N)")


def _nearest_nodes(terrain: ElevationMap, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the grid node nearest each point ``xy`` (n, 2) [m], clipped."""
    ny, nx = terrain.shape
    cols = np.clip(np.rint((xy[:, 0] - terrain.origin[0]) / terrain.spacing[0]), 0, nx - 1)
    rows = np.clip(np.rint((xy[:, 1] - terrain.origin[1]) / terrain.spacing[1]), 0, ny - 1)
    return rows.astype(int), cols.astype(int)
