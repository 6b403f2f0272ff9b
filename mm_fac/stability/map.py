"""One state's stability problem, built once: the affine maps and the linear constraints.

``stability_map(robot, terrain, state)`` chains posture -> base kinematics -> required wrench
-> contact forces -> constraints (see mm_fac.conventions). Everything in it is exact for the
state and affine in the control ``u``; counting (FAC), plotting and planning read from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from mm_fac import fac
from mm_fac.conventions import GRID_POINTS
from mm_fac.errors import GridTooLargeError, InputError
from mm_fac.fac import (
    COUNT_LIMITS,
    AccelerationGrid,
    FacEstimate,
    count_work,
    estimate_count,
)
from mm_fac.fac.constraints import Constraints
from mm_fac.motion import kinematics, posture
from mm_fac.motion.state import State
from mm_fac.physics import contact, dynamics, margins, tipover
from mm_fac.physics.contact import ContactModel, as_contact_model
from mm_fac.robot.model import Robot
from mm_fac.robot.wheels import Wheels
from mm_fac.world.terrain import Plane, Terrain

ESTIMATE_HALF_WIDTH = 0.002
"""Default half-width of an estimated FAC's interval, as a share of the grid."""
ESTIMATE_CONFIDENCE = 0.95
"""Default confidence of an estimated FAC's interval."""
MARGINS = {"ssm": "ssm", "nesm": "nesm", "energy": "tipping_energy"}
"""The margins beside the force angle, by name: the :class:`StabilityMap` method of each."""


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """The affine stability problem of one state.

    Attributes
    ----------
    robot : Robot
        The robot (a locked arm is a robot of its own, :meth:`Robot.locked`).
    state : State
        The state.
    contact : ContactModel
        Contact model, friction and cut-off.
    motion : kinematics.BaseMotion
        Chassis motion, affine in ``u``.
    wrench : dynamics.Wrench
        Required wrench ``D(u)`` at the chassis CoM, in W.
    forces : contact.ContactForces
        ``C(u)`` and the stability constraints ``G u <= h`` (eq. 33).
    tipover_geometry : tipover.TipoverAxes
        Support polygon axes about the whole robot's CoM (the ``k`` edges of
        ``robot.wheels.support_order()``).
    net_wrench : dynamics.Wrench
        Net gravity + inertia wrench about the whole robot's CoM (for tip-over).
    tipover : Constraints
        "Every force angle >= 0" as ``G u <= h`` (``k`` rows, one per support polygon edge).
    """

    robot: Robot
    state: State
    contact: ContactModel
    motion: kinematics.BaseMotion
    wrench: dynamics.Wrench
    forces: contact.ContactForces
    tipover_geometry: tipover.TipoverAxes
    net_wrench: dynamics.Wrench
    tipover: Constraints
    _counts: dict[tuple[AccelerationGrid, str, float | None], int] = field(
        default_factory=dict, init=False, repr=False, compare=False)

    @property
    def constraints(self) -> Constraints:
        """The stability constraints ``G u <= h`` (eq. 33) with their row names."""
        return self.forces.constraints

    @property
    def G(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Stability constraint matrix (m, n_u)."""
        return self.forces.G

    @property
    def h(self) -> np.ndarray:
        """Stability constraint bounds (m,)."""
        return self.forces.h

    @property
    def tipover_G(self) -> np.ndarray:  # noqa: N802 - the paper's name
        """Tip-over rows' matrix (k, n_u)."""
        return self.tipover.G

    @property
    def tipover_h(self) -> np.ndarray:
        """Tip-over rows' bounds (k,)."""
        return self.tipover.h

    @property
    def n_controls(self) -> int:
        """Length of ``u``: 2, or 2 + n_arm with a free arm."""
        return self.motion.n_controls

    def tipover_margin(self, u: np.ndarray) -> float:
        """Force-angle measure for control ``u`` [N rad] (> 0 stable)."""
        return tipover.tipover_margin(self.tipover_geometry, self.net_wrench(u))

    @property
    def support_points(self) -> np.ndarray:
        """The support polygon's vertices (k, 3) in W, in support order (CCW from above)."""
        return self.motion.posture.contacts[list(_support_order(self.robot.wheels))]

    def net_force(self, u: np.ndarray | None = None) -> np.ndarray:
        """Net gravity + inertia force ``f_r`` (3,) [N] for control ``u`` (default 0: at rest)."""
        u = np.zeros(self.n_controls) if u is None else np.asarray(u, float)
        return self.net_wrench(u)[:3]

    def ssm(self, u: np.ndarray | None = None) -> float:
        """Static stability margin [m] along the net force for ``u`` (default 0; > 0 stable).

        :func:`mm_fac.physics.margins.static_stability_margin` of the support polygon and the
        whole robot's CoM, projected along ``f_r(u)`` (gravity at rest).
        """
        return margins.static_stability_margin(self.support_points, self.tipover_geometry.com,
                                               self.net_force(u))

    def nesm(self, u: np.ndarray | None = None) -> float:
        """Normalised energy stability margin [m], its rise measured along ``-f_r(u)``.

        At rest (``u = 0`` and no speed) ``f_r`` is the weight: the NESM of Hirose et al.
        (:func:`mm_fac.physics.margins.normalized_energy_stability_margin`).
        """
        return margins.normalized_energy_stability_margin(
            self.support_points, self.tipover_geometry.com, -self.net_force(u))

    def tipping_energy(self, u: np.ndarray | None = None) -> float:
        """Tipping energy [J]: ``|f_r(u)| NESM`` (``m g NESM`` at rest)."""
        return margins.tipping_energy(self.support_points, self.tipover_geometry.com,
                                      self.robot.total_mass, self.net_force(u))

    def margin(self, name: str, u: np.ndarray | None = None) -> float:
        """A margin by name: ``tipover`` [N rad], ``ssm``, ``nesm`` [m], ``energy`` [J]."""
        u = np.zeros(self.n_controls) if u is None else np.asarray(u, float)
        if name == "tipover":
            return self.tipover_margin(u)
        if name in MARGINS:
            return getattr(self, MARGINS[name])(u)
        raise InputError(f"margin must be 'tipover' or one of {sorted(MARGINS)}, got {name!r}")

    def fac(self, grid: AccelerationGrid | None = None, method: str = "fast") -> int:
        """FAC, exact: grid controls with ``G u <= h`` (eq. 33); default grid :func:`default_grid`.

        Counted once per grid and method, then remembered.

        Raises
        ------
        GridTooLargeError
            The grid is beyond the counter's budget (:data:`mm_fac.fac.COUNT_LIMITS`, e.g.
            more than 100^4 points: more than two free arm joints); :meth:`fac_estimate` gives
            the count with a confidence interval, :meth:`fac_or_estimate` its rounded value.
        """
        grid = default_grid(self.robot) if grid is None else grid
        key = (grid, method, None)
        if key not in self._counts:
            try:  # the counter refuses a grid beyond its budget before any work
                self._counts[key] = state_fac(self, grid, method)
            except GridTooLargeError as error:
                raise error.with_hint(
                    "StabilityMap.fac_estimate() estimates it with a confidence interval, "
                    "StabilityMap.fac_or_estimate() gives the estimate's rounded count") from None
        return self._counts[key]

    def fac_or_estimate(self, grid: AccelerationGrid | None = None,
                        half_width: float = ESTIMATE_HALF_WIDTH) -> int:
        """FAC exact within the counter's budget, else the rounded count of :meth:`fac_estimate`.

        :func:`fac_is_exact` tells which for a grid; ``half_width`` (a share of the grid) is
        the estimate's. The planners' measure of a state, whatever its number of free joints.
        Counted once per grid (and half-width, when estimated), then remembered.
        """
        grid = default_grid(self.robot) if grid is None else grid
        if fac_is_exact(grid):
            return self.fac(grid)
        key = (grid, "estimate", half_width)
        if key not in self._counts:
            self._counts[key] = round(self.fac_estimate(grid, half_width=half_width).count)
        return self._counts[key]

    def fac_estimate(self, grid: AccelerationGrid | None = None, *,
                     half_width: float = ESTIMATE_HALF_WIDTH,
                     confidence: float = ESTIMATE_CONFIDENCE, seed: int = 0) -> FacEstimate:
        """FAC with its confidence interval (:func:`mm_fac.fac.estimate_count`).

        Exact (``exact=True``, a zero-width interval) within the counter's budget; else a
        sampled estimate whose interval covers the count with probability ``>= confidence``,
        ``half_width`` its half-width as a share of the grid.
        """
        grid = default_grid(self.robot) if grid is None else grid
        return estimate_count(self.G, self.h, grid, half_width=half_width,
                              confidence=confidence, seed=seed)

    def normalized_fac(self, grid: AccelerationGrid | None = None) -> float:
        """Exact FAC / FAC of the same robot at rest on flat ground, arm at home, same grid.

        0 if the flat-ground FAC is 0. Raises :class:`~mm_fac.errors.GridTooLargeError` beyond
        the counter's budget like :meth:`fac`; :func:`normalized_estimate` estimates it there.
        """
        grid = default_grid(self.robot) if grid is None else grid
        count = self.fac(grid)
        reference = flat_ground_fac(self.robot, grid, self.contact)
        return count / reference if reference else 0.0


def stability_map(
    robot: Robot, terrain: Terrain, state: State,
    contact_model: ContactModel | str | None = None, *,
    derivs: posture.PostureDerivatives | None = None,
) -> StabilityMap:
    """Build the affine stability problem of ``state`` (eq. 16-38).

    Parameters
    ----------
    robot : Robot
        Base, with a free arm (its accelerations are controls), a locked arm
        (:meth:`Robot.locked`) or none.
    terrain : Terrain
        Ground.
    state : State
        Pose, speeds, arm angles [rad] and rates [rad/s] (``robot.n_arm`` of them).
    contact_model : ContactModel or str, optional
        Contact model, friction and cut-off; a name (``"paper"``, ``"compliant"``) takes the
        default friction; default ``ContactModel()``.
    derivs : PostureDerivatives, optional
        Exact posture derivatives at the state if already known (as
        :func:`stability_map_batch` computes them).

    The control is ``u = (vdot [m/s^2], heading_accel [rad/s^2], arm accelerations
    [rad/s^2])``, of length ``2 + robot.n_arm``.
    """
    model = as_contact_model(contact_model)
    _check_state(robot, state)
    n_u = 2 + robot.n_arm
    motion = kinematics.base_motion(terrain, robot.wheels, state, n_controls=n_u,
                                    derivs=derivs)
    wrench = dynamics.required_wrench(robot, motion, state)
    pose = motion.posture
    normals = terrain.normal(pose.contacts[:, 0], pose.contacts[:, 1])
    frames = contact.contact_frames(normals, pose.contacts, motion.com_position,
                                    motion.rotation)
    wheels = robot.wheels
    matrix = contact.contact_matrix(frames, model.name, wheels.carries)
    forces = contact.solve_contact(matrix, wrench, model, wheels, pose.gaps)
    com = motion.com_position + motion.rotation @ robot.com(state.arm_angles)
    support = _support_order(wheels)
    geometry = tipover.tipover_axes(pose.contacts[list(support)], com)
    net = tipover.net_wrench_at_com(wrench, motion.com_position, com)
    tip_g, tip_h = tipover.tipover_constraints(geometry, net)
    return StabilityMap(robot=robot, state=state, contact=model, motion=motion, wrench=wrench,
                        forces=forces, tipover_geometry=geometry, net_wrench=net,
                        tipover=Constraints(tip_g, tip_h, _tipover_names(wheels.names, support)))


def _check_state(robot: Robot, state: State) -> None:
    if state.n_arm != robot.n_arm:
        held = " (its arm is locked: give the state no arm angles)" if robot.is_locked else ""
        raise InputError(
            f"state has {state.n_arm} arm joints but robot {robot.name!r} has {robot.n_arm}"
            + held)


@lru_cache(maxsize=16)
def _support_order(wheels: Wheels) -> tuple[int, ...]:
    """The support polygon's vertices (:meth:`Wheels.support_order`), once per wheel set."""
    return tuple(int(i) for i in wheels.support_order())


@lru_cache(maxsize=16)
def _tipover_names(wheel_names: tuple[str, ...], support: tuple[int, ...]) -> tuple[str, ...]:
    """Names of the tip-over rows: one per support polygon edge, vertex i -> i + 1.

    ``"tip-over axis front_left-rear_left"``: the contacts at the edge's ends.
    """
    ends = [wheel_names[i] for i in support]
    return tuple(f"tip-over axis {a}-{b}" for a, b in zip(ends, ends[1:] + ends[:1],
                                                           strict=True))


def stability_map_batch(
    robot: Robot, terrain: Terrain, states: Sequence[State], contact_model: ContactModel,
) -> list[StabilityMap]:
    """:func:`stability_map` of many states, computed together (a planner node's children).

    ``contact_model`` is a :class:`ContactModel` (the entry points make one of a name).

    One batched posture solve for all, then kinematics, contact matrices, truncated
    pseudo-inverses (each state its own rank), constraints and tip-over rows vectorised over
    the states; only RNEA runs per state. The maps equal those of :func:`stability_map`.
    """
    if not states:
        return []
    for state in states:
        _check_state(robot, state)
    states = list(states)
    n_u = 2 + robot.n_arm
    derivs = posture.derivatives(terrain, robot.wheels, [s.x for s in states],
                                 [s.y for s in states], [s.heading for s in states])
    motions = kinematics.base_motion_batch(states, n_u, derivs)
    offsets, gains = dynamics.required_wrench_batch(robot, motions, states)
    wheels = robot.wheels
    contacts = derivs.posture.contacts  # (k, n, 3)
    normals = terrain.normal(contacts[..., 0], contacts[..., 1])
    matrices = contact.contact_matrix_batch(normals, contacts, motions.com_position,
                                            motions.rotation, contact_model.name,
                                            wheels.carries)
    wrenches = [dynamics.Wrench(offsets[i], gains[i]) for i in range(len(states))]
    forces = contact.solve_contact_batch(matrices, wrenches, contact_model, wheels,
                                         derivs.posture.gaps)
    body_com = (np.array([robot.com(s.arm_angles) for s in states]) if robot.n_arm
                else robot.com(None)[None, :])
    com = motions.com_position + np.einsum("kij,kj->ki", motions.rotation,
                                           np.broadcast_to(body_com, (len(states), 3)))
    support = _support_order(wheels)
    axes, levers = tipover.tipover_axes_batch(contacts[:, list(support)], com)
    net_offsets, net_gains = tipover.net_wrench_at_com_batch(offsets, gains, motions.com_position,
                                                             com)
    tip_g, tip_h = tipover.tipover_constraints_batch(axes, levers, net_offsets, net_gains)
    tip_names = _tipover_names(wheels.names, support)
    maps = []
    for i, state in enumerate(states):
        motion = motions.at(i, derivs.posture_at(i))
        maps.append(StabilityMap(
            robot=robot, state=state, contact=contact_model, motion=motion, wrench=wrenches[i],
            forces=forces[i],
            tipover_geometry=tipover.TipoverAxes(com=com[i], axes=axes[i], levers=levers[i]),
            net_wrench=dynamics.Wrench(net_offsets[i], net_gains[i]),
            tipover=Constraints(tip_g[i], tip_h[i], tip_names)))
    return maps


# ----------------------------------------------------------------------------------------------
# counting and normalising


def default_grid(robot: Robot, *, points: int = GRID_POINTS) -> AccelerationGrid:
    """The FAC grid of ``robot``: 2-D ``(vdot, heading_accel)``, plus one axis per free joint.

    Bounds (``mm_fac.conventions``): ``vdot`` in [-5, 5] m/s^2, ``heading_accel`` and each arm
    joint in [-20, 20] rad/s^2, ``points`` values per axis. URDFs carry no acceleration limits,
    so every arm's joints share these bounds; the paper arm's axes are named ``phi1_ddot``,
    ``phi2_ddot``, other arms' and any selection's ``<joint>_ddot`` (the free joints of
    :meth:`~mm_fac.robot.model.Robot.with_free_joints`).
    """
    if robot.has_free_arm:
        paper = robot.arm_name == "paper" and not robot.held_joints
        names = None if paper else robot.arm_joint_names
        return AccelerationGrid.with_arm(points=points, n_arm=robot.n_arm, joint_names=names)
    return AccelerationGrid.base(points=points)


def fac_is_exact(grid: AccelerationGrid) -> bool:
    """Whether FACs on ``grid`` are counted exactly (else estimated): within the budget."""
    return count_work(grid.points, "fast") <= COUNT_LIMITS["fast"]


def state_fac(smap: StabilityMap, grid: AccelerationGrid, method: str = "fast") -> int:
    """FAC of a state: grid controls with ``G u <= h`` (eq. 33)."""
    return fac.count(smap.G, smap.h, grid, method=method)


def _flat_reference(robot: Robot, grid: AccelerationGrid, contact_model: ContactModel | None
                    ) -> tuple[int, float]:
    model = ContactModel() if contact_model is None else contact_model
    return _flat_reference_of(robot.reference_robot, grid, model)


@lru_cache(maxsize=64)
def _flat_reference_of(robot: Robot, grid: AccelerationGrid, contact_model: ContactModel
                       ) -> tuple[int, float]:
    smap = _flat_map(robot, contact_model)
    return smap.fac_or_estimate(grid), smap.tipover_margin(np.zeros(smap.n_controls))


@lru_cache(maxsize=64)
def _flat_map(robot: Robot, contact_model: ContactModel) -> StabilityMap:
    """``robot`` at rest on flat ground, arm at home (``robot`` already the reference)."""
    rest = State(0.0, 0.0, 0.0, arm_angles=robot.arm_home)
    return stability_map(robot, Plane(0.0), rest, contact_model)


class NormalizedEstimate(NamedTuple):
    """A normalised FAC, its interval, whether it is exact, and the estimates behind it."""

    value: float
    interval: tuple[float, float]
    exact: bool
    count: FacEstimate | None
    """The state's estimated count (None when exact)."""
    reference: FacEstimate | None
    """The flat-ground reference's estimated count (None when exact)."""


def normalized_estimate(smap: StabilityMap, grid: AccelerationGrid | None = None, *,
                        half_width: float = ESTIMATE_HALF_WIDTH,
                        confidence: float = ESTIMATE_CONFIDENCE, seed: int = 0
                        ) -> NormalizedEstimate:
    """Normalised FAC of ``smap``, its interval and whether it is exact.

    Exact within the counter's budget (a zero-width interval). Beyond it, the state's count
    and the flat-ground reference's are both estimated (:meth:`StabilityMap.fac_estimate`), each
    at confidence ``1 - (1 - confidence) / 2``, and the interval is ``[low / reference_high,
    high / reference_low]``: it covers the normalised FAC with probability ``>= confidence``
    (union bound).
    """
    grid = default_grid(smap.robot) if grid is None else grid
    if fac_is_exact(grid):
        value = smap.normalized_fac(grid)
        return NormalizedEstimate(value, (value, value), True, None, None)
    each = 1.0 - (1.0 - confidence) / 2.0
    count = smap.fac_estimate(grid, half_width=half_width, confidence=each, seed=seed)
    reference = _flat_map(smap.robot.reference_robot, smap.contact).fac_estimate(
        grid, half_width=half_width, confidence=each, seed=seed)
    if reference.interval[0] <= 0:
        return NormalizedEstimate(0.0, (0.0, math.inf), False, count, reference)
    return NormalizedEstimate(
        count.count / reference.count,
        (count.interval[0] / reference.interval[1], count.interval[1] / reference.interval[0]),
        False, count, reference)


def flat_ground_fac(robot: Robot, grid: AccelerationGrid,
                    contact_model: ContactModel | None = None) -> int:
    """FAC at rest on flat ground, arm at home (a locked arm: held at home): the normaliser.

    Exact within the counter's budget, else the estimate's rounded count
    (:meth:`StabilityMap.fac_or_estimate`). Every locked configuration of one arm shares one
    reference, the arm locked at home (:attr:`Robot.reference_robot`); ``contact_model``
    default ``ContactModel()``.
    """
    return _flat_reference(robot, grid, contact_model)[0]


def flat_ground_tipover(robot: Robot, grid: AccelerationGrid,
                        contact_model: ContactModel | None = None) -> float:
    """Tip-over margin at rest on flat ground, arm at home [N rad]: its normaliser."""
    return _flat_reference(robot, grid, contact_model)[1]


def flat_ground_margin(robot: Robot, name: str, contact_model: ContactModel | None = None
                       ) -> float:
    """A margin at rest on flat ground, arm at home: its normaliser.

    ``name`` as :meth:`StabilityMap.margin`: ``tipover``, ``ssm``, ``nesm``, ``energy``.
    """
    model = ContactModel() if contact_model is None else contact_model
    return _flat_map(robot.reference_robot, model).margin(name)
