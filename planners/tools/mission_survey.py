"""Receding-horizon missions measured: ``python -m planners.tools.mission_survey``.

``[--pairs N] [--simulate] [--json]``.

Cases: the demo's scenario (``mobile_manipulator``: the paper's base with its free 2-DOF arm,
its sinusoid, its start and goal, its contact model) and ``--pairs`` seeded start/goal
pairs (``--pairs-seed``, :func:`planners.studies.definition.random_pairs`, the default study's
draw) on ``paper_base_1``'s robot and terrain (the base alone) with the default contact model
(``compliant``, or ``--contact-model``). Each is a :func:`planners.run_mission` with sensor
radius ``--sensor-radius`` (4 m), replanning every ``--replan-period`` (1 s) within
``--replan-budget`` [s] (default: the period) or ``--max-expansions`` per replan, and its
offline plan on the whole true map with the same planner settings (``--time-limit``,
default the scenario's, no expansion budget).

Per case: status, executed path length against the offline plan's, replans (reused,
failed), the replans' planning times, least normalised FAC along the executed path; with
``--simulate`` (MuJoCo, closed loop) the lift-off seconds (summed over the wheels) and the
largest tracking error. Summary: reach rate, median length ratio (executed / offline, cases
both reached), median and 95th percentile of every searching replan's time, least FAC.

Timings are of this machine at this moment (the replans' wall-clock budgets make the
missions themselves depend on it). Not a test.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

import planners
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from planners.experiments.runs import robot_and_start
from planners.studies.definition import random_pairs

__all__ = ["main", "survey"]


def _case(name: str, robot: Any, terrain: Any, start: State, goal: Sequence[float],
          config: planners.PlannerConfig, settings: planners.MissionSettings) -> dict[str, Any]:
    began = time.perf_counter()
    mission = planners.run_mission(robot, terrain, start, goal, config, settings)
    s = mission.summary
    searched = [r.planning_seconds for r in mission.replans if r.status != "reused"]
    ratio = (s["executed_path_length"] / s["offline_path_length"]
             if mission.status == "reached" and s["offline_path_length"] else None)
    lift = s["lift_off_seconds"]
    return {"case": name, "status": mission.status, "message": mission.message,
            "executed_path_length": s["executed_path_length"],
            "offline_path_length": s["offline_path_length"], "length_ratio": ratio,
            "replans": s["replans"], "reused": s["reused"], "failed": s["failed"],
            "replan_seconds": searched, "min_normalized_fac": s["min_normalized_fac"],
            "lift_off_seconds": None if lift is None else float(sum(lift)),
            "max_tracking_error": s["max_tracking_error"], "duration": s["duration"],
            "seconds": time.perf_counter() - began}


def survey(pairs: int = 20, pairs_seed: int = 0, simulate: bool = False,
           sensor_radius: float = 4.0, replan_period: float = 1.0,
           replan_budget: float | None = None, max_expansions: int | None = None,
           contact_model: str | None = None, demo: bool = True,
           time_limit: float | None = None) -> dict[str, Any]:
    """The rows (one per case) and the summary of the module's survey."""
    settings = planners.MissionSettings(sensor_radius=sensor_radius,
                                        replan_period=replan_period,
                                        replan_budget=replan_budget,
                                        replan_expansions=max_expansions, simulate=simulate)
    rows = []
    if demo:
        scenario = planners.load_scenario("mobile_manipulator")
        config = scenario.planner
        if time_limit is not None:
            config = replace(config, time_limit=time_limit)
        robot, start, _ = robot_and_start(scenario, "free")
        rows.append(_case("mobile_manipulator", robot, scenario.terrain(), start,
                          scenario.goal, config, settings))
    if pairs:
        scenario = planners.load_scenario("paper_base_1")
        config = replace(scenario.planner, contact=ContactModel(contact_model)
                         if contact_model else ContactModel())
        if time_limit is not None:
            config = replace(config, time_limit=time_limit)
        robot, _, _ = robot_and_start(scenario, "none")
        terrain = scenario.terrain()
        for k, ((x, y, heading), goal) in enumerate(random_pairs(pairs, pairs_seed)):
            rows.append(_case(f"pair_{k:02d}", robot, terrain, State(x, y, heading), goal,
                              config, settings))
    times = [t for r in rows for t in r["replan_seconds"]]
    ratios = [r["length_ratio"] for r in rows if r["length_ratio"] is not None]
    summary = {
        "cases": len(rows),
        "reached": sum(r["status"] == "reached" for r in rows),
        "reach_rate": (sum(r["status"] == "reached" for r in rows) / len(rows)) if rows
        else None,
        "median_length_ratio": statistics.median(ratios) if ratios else None,
        "median_replan_seconds": statistics.median(times) if times else None,
        "p95_replan_seconds": float(np.percentile(times, 95)) if times else None,
        "min_normalized_fac": min((r["min_normalized_fac"] for r in rows), default=None),
        "lift_off_seconds": (sum(r["lift_off_seconds"] or 0.0 for r in rows) if simulate
                             else None),
        "max_tracking_error": (max((r["max_tracking_error"] or 0.0 for r in rows), default=0.0)
                               if simulate else None),
        "settings": settings.as_dict(), "max_expansions": max_expansions,
        "time_limit": time_limit,
        "contact_model": contact_model or ContactModel().name,
    }
    return {"rows": rows, "summary": summary}


def _number(value: Any, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.{digits}f}"


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from mm_fac.conventions import CONTACT_MODELS
    from planners.cli.options import Parser, add_json, int_at_least, positive_float

    parser = Parser(prog="python -m planners.tools.mission_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--pairs", type=int_at_least("--pairs", 0), default=20,
                        help="seeded start/goal pairs of paper_base_1 (default: 20)")
    parser.add_argument("--pairs-seed", type=int_at_least("--pairs-seed", 0), default=0,
                        help="seed of the pairs' draw (default: 0)")
    parser.add_argument("--no-demo", action="store_true",
                        help="leave out the demo's scenario (mobile_manipulator)")
    parser.add_argument("--simulate", action="store_true",
                        help="execute in MuJoCo (the [sim] extra): lift-off, tracking error")
    parser.add_argument("--sensor-radius", type=positive_float("--sensor-radius"),
                        default=4.0, metavar="M", help="sensor radius [m] (default: 4)")
    parser.add_argument("--replan-period", type=positive_float("--replan-period"),
                        default=1.0, metavar="S", help="replan period [s] (default: 1)")
    parser.add_argument("--replan-budget", type=positive_float("--replan-budget"),
                        default=None, metavar="S",
                        help="wall-clock limit of each replan [s] (default: the period)")
    parser.add_argument("--max-expansions", type=int_at_least("--max-expansions", 1),
                        default=None, help="node budget of each replan, not of the offline "
                                           "plan (default: none)")
    parser.add_argument("--time-limit", type=positive_float("--time-limit"), default=None,
                        metavar="S", help="the planner's time limit [s]: the offline plan's "
                                          "and the first plan's (default: the scenario's)")
    parser.add_argument("--contact-model", choices=CONTACT_MODELS, default=None,
                        help="the pairs' contact model (default: compliant, the project's)")
    add_json(parser)
    args = parser.parse_args(argv)
    result = survey(args.pairs, args.pairs_seed, args.simulate, args.sensor_radius,
                    args.replan_period, args.replan_budget, args.max_expansions,
                    args.contact_model, demo=not args.no_demo, time_limit=args.time_limit)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{'case':<20}{'status':<9}{'exec [m]':>9}{'offline [m]':>12}{'ratio':>7}"
          f"{'replans':>8}{'reused':>7}{'median [s]':>11}{'least FAC':>10}{'lift-off [s]':>13}"
          f"{'track [m]':>10}")
    for r in result["rows"]:
        median = statistics.median(r["replan_seconds"]) if r["replan_seconds"] else None
        print(f"{r['case']:<20}{r['status']:<9}{_number(r['executed_path_length']):>9}"
              f"{_number(r['offline_path_length']):>12}{_number(r['length_ratio']):>7}"
              f"{r['replans']:>8}{r['reused']:>7}{_number(median):>11}"
              f"{_number(r['min_normalized_fac'], 3):>10}{_number(r['lift_off_seconds']):>13}"
              f"{_number(r['max_tracking_error'], 3):>10}")
    s = result["summary"]
    print(f"reached {s['reached']} of {s['cases']}; executed / offline length median "
          f"{_number(s['median_length_ratio'])}; replan time median "
          f"{_number(s['median_replan_seconds'])} s, 95th percentile "
          f"{_number(s['p95_replan_seconds'])} s; least normalised FAC "
          f"{_number(s['min_normalized_fac'], 3)}")
    if args.simulate:
        print(f"simulated: lift-off {_number(s['lift_off_seconds'])} s in all, tracking error "
              f"max {_number(s['max_tracking_error'], 3)} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
