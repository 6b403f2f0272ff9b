"""One entry for every planning algorithm: :func:`plan` runs the one ``config.planner`` names.

The dispatcher: ``search`` (:mod:`planners.algorithms.search`, the default), ``greedy``
(:mod:`planners.algorithms.greedy`, the paper's) and the OMPL peers ``ompl-rrt``,
``ompl-kpiece``, ``ompl-est`` (:mod:`planners.algorithms.ompl_peer`, imported only when asked
for: the ``[ompl]`` extra). All take the same arguments and return the same
:class:`~mm_fac.trajectory.Trajectory` format.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mm_fac.motion.state import State
from mm_fac.robot.model import Robot
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain
from planners.algorithms import greedy, search
from planners.algorithms.config import PLANNER_NAMES, PlannerConfig, resolve_v_min

Progress = Callable[[int, float, float | None], None]
"""Called as the planner goes with (steps or expansions, distance to the goal [m], normalised
FAC: of the newest state (greedy) or the least along the best path (search))."""

STATUSES: tuple[str, ...] = tuple(dict.fromkeys(greedy.STATUSES + search.STATUSES))
"""Every status a planner of :data:`~planners.algorithms.config.PLANNER_NAMES` ends with."""


def plan(robot: Robot, terrain: Terrain, start: State, goal: tuple[float, float],
         config: PlannerConfig | None = None, progress: Progress | None = None,
         metadata: dict[str, Any] | None = None) -> Trajectory:
    """Plan from ``start`` to the goal region around ``goal`` = (x [m], y [m]).

    ``config.planner`` selects the algorithm (default ``search``); the trajectory's
    ``metadata`` holds ``status``, ``message``, ``planner``, ``metric`` and the settings
    (``planner_config``, with ``v_min`` resolved from the robot: reverse or forward only).
    """
    config = resolve_v_min(robot, config or PlannerConfig())  # recorded resolved
    assert config.planner in PLANNER_NAMES  # checked by PlannerConfig
    if config.planner == "greedy":
        return greedy.plan(robot, terrain, start, goal, config, progress, metadata)
    if config.planner == "search":
        return search.plan(robot, terrain, start, goal, config, progress, metadata)
    from planners.algorithms import ompl_peer

    return ompl_peer.plan(robot, terrain, start, goal, config, progress, metadata)
