"""The steepest plane a robot stands on at rest, by the uphill direction: the guide's cheap test.

On a plane of slope ``s`` [rad] rising towards ``d`` [rad] the robot at rest with heading
``heading`` is in a posture that depends only on ``s`` and the uphill direction relative to its
heading, ``d - heading``, so whether it is stable there (FAC > 0 at rest,
:func:`planners.algorithms.expansion.stable_states`) is a function of the two.
:class:`RestSlopes` tabulates, for :data:`DIRECTIONS` relative directions, the steepest slope
of a grid of :data:`SLOPE_STEP` steps up to :data:`TOP_SLOPE` below which every slope holds it
(288 maps in one batch, each state on its own plane; once per robot, model and grid in a
process). A ground is then judged by the plane through the heights
under its wheels (least squares, as the closed-form posture of eq. 8-15 fits it): stable when
that plane's slope is at most the table's at its relative direction (interpolated between the
two nearest directions). No posture solve and no map per cell: thousands of cells cost what a
few maps do.

What it leaves out: the ground's curvature and twist under the wheels (the twist's preload of
the ``compliant`` model, wheels lifted on a crest) and the arm held elsewhere than at the
table's angles. It is a guess for ordering a search (:mod:`planners.algorithms.cost_to_go`),
never a test a path's state must pass.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
from numpy.typing import ArrayLike

from mm_fac.errors import OutOfMapError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Terrain, broadcast_xy
from planners.algorithms.expansion import stable_states

__all__ = ["DIRECTIONS", "SLOPE_STEP", "TOP_SLOPE", "RestSlopes", "rest_slopes"]

DIRECTIONS = 16
"""Relative uphill directions of the table, ``2 pi k / DIRECTIONS`` [rad]."""

SLOPE_STEP = math.radians(2.5)
"""Slope step [rad] of the table."""

TOP_SLOPE = math.radians(45.0)
"""Steepest slope [rad] the table tests."""

NORMAL_TOLERANCE = math.radians(15.0)
"""Largest angle [rad] between the ground's normal under a contact and the plane through the
contacts at which the table judges the ground (:meth:`RestSlopes.planar`); beyond it the
guide builds the state's stability map."""


class RestSlopes:
    """The steepest plane [rad] ``robot`` stands on at rest, by uphill direction (the module).

    Attributes
    ----------
    steepest : np.ndarray
        (DIRECTIONS,) [rad]: for the uphill direction ``2 pi k / DIRECTIONS`` relative to the
        heading, the steepest slope of the grid below which every grid slope holds the robot
        at rest (0: not even the first step).
    """

    def __init__(self, robot: Robot, contact: ContactModel, grid_points: int = 100):
        grid = default_grid(robot, points=grid_points)
        relative = 2.0 * math.pi * np.arange(DIRECTIONS) / DIRECTIONS
        slopes = np.arange(SLOPE_STEP, TOP_SLOPE + SLOPE_STEP / 2, SLOPE_STEP)
        ground = _SitePlanes(np.repeat(slopes, DIRECTIONS))
        arm = np.zeros(robot.n_arm)
        # uphill along x at every site: a heading of -d puts it at d relative to the heading
        states = [State(float(x), 0.0, -float(d), arm_angles=arm)
                  for x, d in zip(ground.sites, np.tile(relative, slopes.size), strict=True)]
        stable = np.asarray(stable_states(robot, ground, states, contact, grid),
                            dtype=bool).reshape(slopes.size, DIRECTIONS)
        holding = np.cumprod(stable, axis=0).astype(bool)  # every slope up to it holds
        self.steepest = np.where(holding.any(axis=0),
                                 slopes[np.maximum(holding.sum(axis=0) - 1, 0)], 0.0)

    def limit(self, relative: np.ndarray) -> np.ndarray:
        """The steepest slope [rad] at uphill directions ``relative`` to the heading [rad].

        Linear between the table's two nearest directions (periodic).
        """
        position = np.mod(np.asarray(relative, dtype=float), 2.0 * math.pi) / (
            2.0 * math.pi / DIRECTIONS)
        low = np.floor(position).astype(int) % DIRECTIONS
        share = position - np.floor(position)
        return (1.0 - share) * self.steepest[low] + share * self.steepest[(low + 1) % DIRECTIONS]

    def judge(self, robot: Robot, terrain: Terrain, x: np.ndarray, y: np.ndarray,
              heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(stable, planar)``: the table's verdict at rest at each ``(x, y, heading)``.

        In [m, m, rad]. ``stable``: the plane through the heights under its rest contacts
        (least squares) against the table. ``planar``: the ground's normal under every contact
        within :data:`NORMAL_TOLERANCE` of that plane's (else, on a crest, a ditch or a step, the
        table does not apply). Where a contact lies off the map or on unknown ground: not
        stable, and judged (``planar``): no map could stand there either.
        """
        x, y, heading = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, heading))
        body = np.asarray(robot.wheels.rest_contacts, dtype=float)[:, :2]  # (n, 2) in B
        cos, sin = np.cos(heading)[:, None], np.sin(heading)[:, None]
        px = x[:, None] + cos * body[:, 0] - sin * body[:, 1]
        py = y[:, None] + sin * body[:, 0] + cos * body[:, 1]
        jets = np.full(px.shape + (3,), np.nan)  # height and gradient under each contact
        try:
            jets[:] = terrain.jet(px, py)[..., :3]
        except OutOfMapError:  # one by one: only the states touching it are refused
            for k in range(px.shape[0]):
                try:
                    jets[k] = terrain.jet(px[k], py[k])[..., :3]
                except OutOfMapError:
                    pass
        known = np.all(np.isfinite(jets[..., 0]), axis=1)
        stable = np.zeros(x.shape, dtype=bool)
        planar = ~known  # off the map or on unknown ground: judged (closed), no map to build
        if not known.any():
            return stable, planar
        # least-squares plane z = a x + b y + c through each state's contacts
        design = np.stack([px[known] - x[known, None], py[known] - y[known, None],
                           np.ones_like(px[known])], axis=2)  # (k, n, 3)
        normal = np.einsum("kni,knj->kij", design, design)
        rhs = np.einsum("kni,kn->ki", design, jets[known][..., 0])
        a, b, _ = np.linalg.solve(normal, rhs[..., None])[..., 0].T
        slope = np.arctan(np.hypot(a, b))
        relative = np.arctan2(b, a) - heading[known]
        stable[known] = slope <= self.limit(relative) + 1e-12
        # cos(angle) between each contact's normal (-gx, -gy, 1) and the plane's (-a, -b, 1)
        gx, gy = jets[known][..., 1], jets[known][..., 2]
        dot = (gx * a[:, None] + gy * b[:, None] + 1.0) / np.sqrt(
            (gx ** 2 + gy ** 2 + 1.0) * (a ** 2 + b ** 2 + 1.0)[:, None])
        planar[known] = np.min(dot, axis=1) >= math.cos(NORMAL_TOLERANCE)
        return stable, planar


class _SitePlanes(Terrain):
    """Planes side by side: site ``k`` at ``x = SITE_SPACING k`` rises along x at ``slopes[k]``.

    In [rad]: every table state on its own plane, in one batch of maps.
    """

    SITE_SPACING = 50.0

    def __init__(self, slopes: np.ndarray):
        self.gradients = np.tan(np.asarray(slopes, dtype=float))
        self.sites = self.SITE_SPACING * np.arange(self.gradients.size)

    @property
    def spec(self) -> str:
        return f"site-planes:{self.gradients.size}"

    def jet(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        xa, _ = broadcast_xy(x, y)
        site = np.clip(np.rint(xa / self.SITE_SPACING).astype(int), 0, self.gradients.size - 1)
        out = np.zeros(xa.shape + (10,))
        out[..., 0] = self.gradients[site] * (xa - self.sites[site])
        out[..., 1] = self.gradients[site]
        return out


_TABLES: dict[str, RestSlopes] = {}


def rest_slopes(robot: Robot, contact: ContactModel, grid_points: int = 100) -> RestSlopes:
    """:class:`RestSlopes` of ``robot``, ``contact`` and the grid, built once per process.

    Keyed by the robot's name, chassis mass, held joints and rest contacts, the model's
    settings and the grid.
    """
    digest = hashlib.sha1()
    digest.update(repr((robot.name, robot.n_arm, float(robot.base_mass), robot.held_joints,
                        contact.as_dict(), grid_points)).encode())
    digest.update(np.asarray(robot.wheels.rest_contacts, dtype=float).tobytes())
    key = digest.hexdigest()
    if key not in _TABLES:
        _TABLES[key] = RestSlopes(robot, contact, grid_points)
    return _TABLES[key]
