"""Planners on top of mm_fac: the incremental FAC planner, its metrics, scenarios, studies.

One import gives what a script needs::

    import mm_fac as mf
    import planners

    robot, terrain = mf.load_robot("paper"), mf.Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    start = mf.State(-5, -4, 0.5, arm_angles=[0, 0])
    free = planners.plan(robot, terrain, start, goal=(5, 4))
    held = planners.plan(robot.locked([0.0, 0.8]), terrain, mf.State(-5, -4, 0.5), goal=(5, 4))
"""

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the real types for static analysis; at run time they load on first use
    from planners.compare import Comparison, compare, compare_locked
    from planners.demo import run_demo
    from planners.incremental import STATUSES, PlannerConfig, limit_rows, plan
    from planners.metrics import METRICS, get_metric
    from planners.runs import fac_along, robot_and_start, run_plan, summary
    from planners.scenario import Scenario, list_scenarios, load_scenario
    from planners.sweep import sweep

_HOMES = {
    "Comparison": "compare", "compare": "compare", "compare_locked": "compare",
    "run_demo": "demo",
    "STATUSES": "incremental", "PlannerConfig": "incremental", "limit_rows": "incremental",
    "plan": "incremental",
    "METRICS": "metrics", "get_metric": "metrics",
    "fac_along": "runs", "robot_and_start": "runs", "run_plan": "runs", "summary": "runs",
    "Scenario": "scenario", "list_scenarios": "scenario", "load_scenario": "scenario",
    "sweep": "sweep",
}
"""Where each name of the flat API lives; imported on first use, so that the ``mm-fac``
console script does not load matplotlib for a command that plots nothing."""


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        value = getattr(importlib.import_module(f"planners.{_HOMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'planners' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))


class _FlatAPI(types.ModuleType):
    """The package module: a flat-API name always means the function, not its submodule.

    Importing a submodule binds it as an attribute of the package; ``planners.compare`` and
    ``planners.sweep`` would then be the modules or the functions depending on what was
    imported first. The binding is skipped for those names: the attribute is the function
    (loaded by ``__getattr__``), as with eager imports; the module is
    ``sys.modules["planners.compare"]``, and ``from planners.compare import ...`` works as usual.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if (name in _HOMES and isinstance(value, types.ModuleType)
                and value.__name__ == f"{__name__}.{name}"):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _FlatAPI


__all__ = [
    "METRICS",
    "STATUSES",
    "Comparison",
    "PlannerConfig",
    "Scenario",
    "compare",
    "compare_locked",
    "fac_along",
    "get_metric",
    "limit_rows",
    "list_scenarios",
    "load_scenario",
    "plan",
    "robot_and_start",
    "run_demo",
    "run_plan",
    "summary",
    "sweep",
]
