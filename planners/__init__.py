"""Planners on top of mm_fac: the stable-control search, the paper's greedy planner, OMPL peers.

``plan`` runs the algorithm ``PlannerConfig.planner`` names (``search`` by default, ``greedy``
for the paper's incremental planner, ``ompl-rrt``/``ompl-kpiece``/``ompl-est`` with the
``[ompl]`` extra); scenarios, comparisons, the demo and the receding-horizon missions
(``run_mission``: plan on the map as seen, execute, replan) build on it.

With ``mm_fac``, one more import gives what a script needs::

    import mm_fac as mf
    import planners

    robot, terrain = mf.load_robot("paper"), mf.Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    start = mf.State(-5, -4, 0.5, arm_angles=[0, 0])
    free = planners.plan(robot, terrain, start, goal=(5, 4))
    held = planners.plan(robot.locked([0.0, 0.8]), terrain, mf.State(-5, -4, 0.5), goal=(5, 4))
"""

from planners.algorithms.config import PLANNER_NAMES, PlannerConfig
from planners.algorithms.dispatch import STATUSES, plan
from planners.algorithms.metrics import METRICS
from planners.experiments.comparison import Comparison, compare, compare_locked
from planners.experiments.demo import run_demo
from planners.experiments.runs import run_plan
from planners.experiments.scenario import Scenario, list_scenarios, load_scenario
from planners.missions.mission import Mission, MissionSettings, run_mission
from planners.studies.definition import Study, list_studies, load_study, study_from_dict
from planners.studies.runner import StudyResult, format_study, run_study

__all__ = [
    "METRICS",
    "PLANNER_NAMES",
    "STATUSES",
    "Comparison",
    "Mission",
    "MissionSettings",
    "PlannerConfig",
    "Scenario",
    "Study",
    "StudyResult",
    "compare",
    "compare_locked",
    "format_study",
    "list_scenarios",
    "list_studies",
    "load_scenario",
    "load_study",
    "plan",
    "run_demo",
    "run_mission",
    "run_plan",
    "run_study",
    "study_from_dict",
]
