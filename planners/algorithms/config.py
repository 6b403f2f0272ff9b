"""Planner settings, shared by every planning algorithm of :mod:`planners`.

One :class:`PlannerConfig` holds the evolution model's step and limits, the node metric, the
contact model and each algorithm's own settings; ``planner`` selects the algorithm:

- ``search`` (the default): the anytime best-first search over stable controls
  (:mod:`planners.algorithms.search`);
- ``greedy``: the paper's incremental planner, one step deep (:mod:`planners.algorithms.greedy`);
- ``ompl-rrt``, ``ompl-kpiece``, ``ompl-est``: OMPL's control planners through the project's
  propagator and validity check (:mod:`planners.algorithms.ompl_peer`, the ``[ompl]`` extra).

The names do not clash with the node metrics (``fac``, ``distance``, ``tipover``, ``ssm``,
``nesm``, ``energy``), which say
how a state is measured, not how the tree is grown.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from mm_fac.errors import InputError
from mm_fac.fac.constraints import Constraints
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel, as_contact_model
from mm_fac.robot.model import Robot
from planners.algorithms.metrics import METRICS, get_metric

PLANNER_NAMES: tuple[str, ...] = ("search", "greedy", "ompl-rrt", "ompl-kpiece", "ompl-est")
"""The planning algorithms ``PlannerConfig.planner`` selects from."""


GUIDE_TESTS: tuple[str, ...] = ("slopes", "maps")
"""How the search's guide judges a step open (``PlannerConfig.guide_test``)."""


LATTICE_CELLS = ("cell_size", "heading_cell", "speed_cell", "rate_cell", "arm_cell",
                 "arm_rate_cell")
"""The lattice settings of ``search`` (cell sizes)."""


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of a planning run (every algorithm reads the ones it needs).

    Attributes
    ----------
    planner : str
        The algorithm, one of :data:`PLANNER_NAMES` (default ``search``).
    metric : str
        Node metric, ``fac``, ``distance``, ``tipover``, ``ssm``, ``nesm`` or ``energy``: which
        controls are candidates and how a state's stability is measured
        (:mod:`planners.algorithms.metrics`).
    dt : float
        Integration step [s].
    candidates : int
        Candidate controls per step (children per node of ``search``), spread over the
        feasible set.
    max_steps : int
        Step budget: the greedy planner's steps, the longest path of ``search``.
    goal_radius : float
        Goal region radius (horizontal) [m].
    v_min : float or None
        Least speed along the chassis axis [m/s]; negative drives in reverse. ``None`` (the
        default): resolved once per plan from the robot by :func:`resolve_v_min` (``-v_max``
        when reversing is on and the robot's drive reverses, else 0) and recorded resolved
        in the trajectory's ``planner_config``. An explicit value wins.
    v_max : float
        Largest speed along the chassis axis [m/s].
    reverse : bool or None
        Whether the planner may drive in reverse when ``v_min`` is ``None``: ``False`` keeps
        it forward (``v_min = 0``, ``--no-reverse``), ``True`` reverses if the drive can;
        ``None`` (the default) is ``True`` for every planner but ``greedy``, the paper's
        incremental planner, which stays forward as in the paper.
    heading_rate_max : float
        ``|heading_rate|`` limit [rad/s].
    arm_brake_accel : float
        Deceleration [rad/s^2] an arm joint is assumed to brake with, to stop before its
        position limit (see :func:`limit_rows`).
    lookahead : float
        Horizon [s] of the point the distance ``d`` is measured from (see
        :mod:`planners.algorithms.metrics`); 0 is the paper's ``d`` of the child itself.
    grid_points : int
        Points per axis of the acceleration grid (mm_fac.conventions: 100).
    seed : int
        Seed of the candidate draw (the planner is deterministic given it).
    contact : ContactModel
        Contact model, friction and cut-off; given as a model name (``"paper"``,
        ``"lateral"``, ``"cwc"``, ``"compliant"``: the default friction) or ``None``
        (``ContactModel()``), it is made a :class:`ContactModel` at construction, once for
        every planner.
    time_limit : float
        Wall-clock limit [s] of every planner, counted from the plan's entry (the guide's
        set-up, the walls' check and every anytime floor within it): ``search`` and the OMPL
        planners return the partial path closest to the goal (status ``timeout``) when it ends
        before a path, ``greedy`` its path so far (``timeout``). The clock is a safety net: a
        run stopped by it depends on the machine's speed (``max_expansions``, ``max_steps``
        do not).
    first_solution : bool
        ``search`` stops at its first path to the goal instead of improving it until
        ``time_limit``.
    min_fac : float
        ``search``: least normalised FAC of every state of the path (0: FAC > 0 only). It may
        exceed 1: a state can have more feasible accelerations than at rest on flat ground
        (the anytime floors rise towards the start's, which may be above 1).
    stability_weight : float
        ``search``'s cost of a step is ``dt (1 + stability_weight (1 / s - 1))`` [s], ``s``
        the child's normalised FAC (``fac`` metric) or tip-over margin (``tipover``; the
        metric's margin with ``ssm``, ``nesm``, ``energy``) in
        ``[0.01, 1]``; 1 with ``distance`` (:func:`planners.algorithms.search.step_cost`).
    floor_step : float
        ``search`` with the ``fac`` metric: after its first path it plans again with higher
        floors on the normalised FAC of every state (``min_fac``), bisecting up to the start's
        to this resolution (:mod:`planners.algorithms.search`); 0: improves the cost instead.
    heuristic_weight : float
        ``search``'s weight ``w >= 1`` on its time-to-go lower bound: the first path costs at
        most ``w`` times the best one within the lattice.
    max_expansions : int
        ``search``'s node budget, the OMPL planners' propagation budget (0: none; then
        ``time_limit`` bounds them). A run it stops repeats exactly for a seed.
    children : int
        ``search``: candidate controls per node (0: ``candidates``). A free-arm node costs
        about five base nodes (4-D counts): fewer children let the search go deeper.
    hold_steps : int
        ``search``: steps of ``dt`` each child's control is held for; every state on the way
        is recorded and must be stable under it (2: a node reaches twice as far, the tree is
        shallower; 1: a node per step, like the greedy planner).
    turn_weight : float
        ``search``: weight of the time to turn towards the way to the goal [s] in its order
        (:mod:`planners.algorithms.search`); 0 leaves it out.
    guide_cell : float
        ``search``'s cost-to-go map around ground the robot cannot stand on
        (:mod:`planners.algorithms.cost_to_go`): its cell [m]; 0 guides by the straight line only.
    guide_radius : float
        Half-width [m] of the square around the start the guide covers (default 20 m, the
        ground a 10 s search covers; :mod:`planners.algorithms.cost_to_go`): a goal beyond it
        is seeded from the window's boundary by the straight line, so the guide's cost does not
        grow with the distance to the goal.
    cell_size, heading_cell, speed_cell, rate_cell, arm_cell, arm_rate_cell : float
        ``search``'s state lattice: one node per cell of ``(x, y)`` [m], heading [rad], ``v``
        [m/s], heading rate [rad/s], arm angles [rad] and arm rates [rad/s]. The default arm
        rate cell (10 rad/s) is wider than the joints' velocity limits: arm rates do not
        split cells, else nearly every free-arm node has a cell of its own.
    guide_test : str
        How the guide (``guide_cell``) judges a step open: ``"slopes"`` (the default) by the
        plane under the wheels against the steepest plane the robot stands on at rest, by
        direction (:mod:`planners.algorithms.rest_slopes`: no map per cell), ``"maps"`` by a
        stability map at rest per step (FAC > 0; exact, a posture solve and a map each).
    lazy : bool
        ``search`` defers its children (lazy weighted A*): a node's candidate controls are
        queued where they are bound to go (:func:`planners.algorithms.search.predicted_state`)
        at the parent's cost, and each is followed by the evolution model and measured only
        when it comes first (in batches of the best few); ``False`` measures every child of
        every node as it is expanded (the eager search of earlier versions). Both keep only
        stable children; lazy measures a few per node instead of ``children``.
    terrain_sigma : float
        ``K`` [-], standard deviations of the map's height uncertainty a state must bear
        (``search`` and ``greedy``; a map with a variance layer). Each state is also judged on
        the envelope grounds ``h + K sigma`` and ``h - K sigma`` (``sigma = sqrt(variance)``
        per cell, :func:`mm_fac.world.uncertainty.sigma_grounds`): its FAC is the least of
        the three counts, and a state with FAC 0 on any of them is a dead end. 0 (the
        default): the map alone, every result as without it.
    """

    planner: str = "search"
    metric: str = "fac"
    dt: float = 0.2
    candidates: int = 24
    max_steps: int = 250
    goal_radius: float = 0.25
    v_min: float | None = None
    v_max: float = 1.0
    reverse: bool | None = None
    heading_rate_max: float = 1.0
    lookahead: float = 1.0
    arm_brake_accel: float = 10.0
    grid_points: int = 100
    seed: int = 0
    contact: ContactModel = field(default_factory=ContactModel)
    time_limit: float = 10.0
    first_solution: bool = False
    min_fac: float = 0.0
    stability_weight: float = 0.2
    floor_step: float = 0.02
    heuristic_weight: float = 5.0
    max_expansions: int = 0
    children: int = 0
    hold_steps: int = 2
    turn_weight: float = 0.5
    guide_cell: float = 0.5
    guide_radius: float = 20.0
    cell_size: float = 0.25
    heading_cell: float = math.pi / 8
    speed_cell: float = 0.25
    rate_cell: float = 0.5
    arm_cell: float = 0.5
    arm_rate_cell: float = 10.0
    terrain_sigma: float = 0.0
    lazy: bool = True
    guide_test: str = "slopes"

    def __post_init__(self) -> None:
        object.__setattr__(self, "contact", as_contact_model(self.contact))
        if self.planner not in PLANNER_NAMES:
            hint = (" (that is a node metric: set metric=...)"
                    if self.planner in METRICS else "")
            raise InputError(f"planner must be one of {list(PLANNER_NAMES)}, got "
                             f"{self.planner!r}{hint}")
        get_metric(self.metric)
        checks = (("dt", self.dt > 0), ("candidates", self.candidates >= 1),
                  ("max_steps", self.max_steps >= 1), ("goal_radius", self.goal_radius > 0),
                  ("v_min", self.v_min is None or math.isfinite(self.v_min)),
                  ("v_max", self.v_max > (0.0 if self.v_min is None else self.v_min)),
                  ("reverse", self.reverse is None or isinstance(self.reverse, bool)),
                  ("heading_rate_max", self.heading_rate_max > 0),
                  ("grid_points", self.grid_points >= 2), ("lookahead", self.lookahead >= 0),
                  ("arm_brake_accel", self.arm_brake_accel > 0), ("seed", self.seed >= 0),
                  ("time_limit", self.time_limit > 0), ("min_fac", 0 <= self.min_fac < math.inf),
                  ("stability_weight", self.stability_weight >= 0),
                  ("floor_step", 0 <= self.floor_step <= 1),
                  ("heuristic_weight", self.heuristic_weight >= 1),
                  ("max_expansions", self.max_expansions >= 0),
                  ("hold_steps", self.hold_steps >= 1), ("children", self.children >= 0),
                  ("turn_weight", self.turn_weight >= 0),
                  ("guide_cell", self.guide_cell >= 0),
                  ("guide_test", self.guide_test in GUIDE_TESTS),
                  ("guide_radius", math.isfinite(self.guide_radius) and self.guide_radius > 0),
                  ("terrain_sigma", math.isfinite(self.terrain_sigma)
                   and self.terrain_sigma >= 0),
                  *((name, getattr(self, name) > 0) for name in LATTICE_CELLS))
        for name, ok in checks:
            if not ok:
                raise InputError(f"planner setting {name} is out of range: "
                                 f"{getattr(self, name)!r}")
        if self.reverse is False and self.v_min is not None and self.v_min < 0:
            raise InputError(f"planner settings reverse = false and v_min = {self.v_min!r} < 0 "
                             "contradict each other: drop one")

    @property
    def top_speed(self) -> float:
        """Largest ``|v|`` [m/s] the settings allow, forward or in reverse.

        ``max(v_max, -v_min)``; with ``v_min`` unresolved, ``v_max`` (its default is at least
        ``-v_max``).
        """
        return max(self.v_max, 0.0 if self.v_min is None else -self.v_min)

    @property
    def reverses(self) -> bool:
        """Whether the (resolved) settings drive in reverse: ``v_min < 0``."""
        return self.v_min is not None and self.v_min < 0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        out = asdict(self)
        out["contact"] = self.contact.as_dict()
        return out


def default_v_min(robot: Robot, config: PlannerConfig, planner: str | None = None) -> float:
    """The ``v_min`` [m/s] of ``config`` for ``robot``: its own if set, else from the robot.

    ``-v_max`` when the robot's drive reverses (``robot.drive.reverse``) and ``config.reverse``
    is ``True``, or ``None`` for any planner but ``greedy`` (the paper's, forward only); else 0.
    ``planner``: the algorithm that plans (default ``config.planner``).
    """
    if config.v_min is not None:
        return float(config.v_min)
    planner = planner or config.planner
    wanted = planner != "greedy" if config.reverse is None else config.reverse
    return -float(config.v_max) if wanted and robot.drive.reverse else 0.0


def resolve_v_min(robot: Robot, config: PlannerConfig, planner: str | None = None
                  ) -> PlannerConfig:
    """``config`` with ``v_min`` a number (:func:`default_v_min`): what a plan runs and records.

    Every planning entry point calls it once (``planner``: its algorithm, default
    ``config.planner``); a resolved config is returned as it is.
    """
    if config.v_min is not None:
        return config
    return replace(config, v_min=default_v_min(robot, config, planner))


def drive_rows(robot: Robot, state: State, dt: float) -> Constraints:
    """The drive's limits after one step as rows ``G u <= h`` (exact: linear in u).

    ``robot.drive.speed_rows()`` gives ``G_d (v, heading_rate) <= h_d``; after the step
    ``(v, heading_rate)' = (v + vdot dt, heading_rate + heading_accel dt)``, so
    ``G_d dt (vdot, heading_accel) <= h_d - G_d (v, heading_rate)``: the wheel-speed coupling
    ``|v| + |heading_rate| track / 2 <= max_wheel_speed`` of a skid or differential drive,
    ``|v| <= max_speed``, ``|heading_rate| <= max_heading_rate``, ``v >= 0`` without reverse.
    No rows for a drive without limits (the paper's).
    """
    g, h, names = robot.drive.speed_rows()
    rows = np.zeros((g.shape[0], 2 + robot.n_arm))
    rows[:, :2] = g * dt
    bounds = h - g @ np.array([state.v, state.heading_rate])
    return Constraints(rows, bounds, tuple(f"drive: {n} after the step" for n in names))


def limit_rows(robot: Robot, state: State, config: PlannerConfig) -> Constraints:
    """Velocity, drive and joint limits after one step as rows ``G u <= h`` (exact: linear in u).

    ``v_min <= v + vdot dt <= v_max`` (``v_min`` unresolved: :func:`default_v_min`),
    ``|heading_rate + heading_accel dt| <= max``, the drive's limits (:func:`drive_rows`) and, for
    a free arm, ``|phi_dot + phi_ddot dt| <= limit`` and the joint able to stop before its
    position limit: ``phi' + phi_dot' * limit / (2 a) <= upper`` (and the mirror for
    ``lower``), with ``phi'``, ``phi_dot'`` after the step and ``a = arm_brake_accel`` — a
    linear, conservative form of ``phi_dot'^2 / (2 a) <= upper - phi'`` valid for
    ``|phi_dot'| <= limit``.
    """
    dt = config.dt
    n_controls = 2 + robot.n_arm
    rows, bounds, names = [], [], []

    def add(column: int, coefficient: float, upper: float, lower: float, what: str) -> None:
        row = np.zeros(n_controls)
        row[column] = coefficient
        rows.extend([row, -row])
        bounds.extend([upper, -lower])
        names.extend([f"{what} <= max", f"{what} >= min"])

    add(0, dt, config.v_max - state.v, default_v_min(robot, config) - state.v,
        "v after the step")
    add(1, dt, config.heading_rate_max - state.heading_rate,
        -config.heading_rate_max - state.heading_rate, "heading_rate after the step")
    for j in range(robot.n_arm):
        joint = robot.arm_joint_names[j]
        rate, angle = state.arm_rates[j], state.arm_angles[j]
        limit = robot.arm_velocity_limit[j]
        add(2 + j, dt, limit - rate, -limit - rate, f"{joint} rate after the step")
        brake = limit / (2.0 * config.arm_brake_accel)
        row = np.zeros(n_controls)
        row[2 + j] = 0.5 * dt**2 + dt * brake
        rows.extend([row, -row])
        reach = angle + rate * dt
        bounds.extend([robot.arm_upper[j] - reach - rate * brake,
                       reach - rate * brake - robot.arm_lower[j]])
        names.extend([f"{joint} stops before its upper limit",
                      f"{joint} stops before its lower limit"])
    limits = Constraints(np.array(rows), np.array(bounds), tuple(names))
    drive = drive_rows(robot, state, dt)
    return limits & drive if drive.n_rows else limits


