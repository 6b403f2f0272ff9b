"""Reversing on and off: ``python -m planners.tools.reverse_survey [--pairs N] [--json]``.

1. **The uphill start** (:data:`UPHILL`): at rest on the default study's terrain (paper_base_1's
   sinusoid, the default lateral model), facing straight up a 24 deg slope, where every
   stable control has ``vdot < 0`` (``max_stable_vdot``, over the FAC grid's stable points):
   the search (default settings) to the valley floor behind it (:data:`DOWNHILL_GOAL`), with
   reversing on (the default) and off (``reverse = false``): status, planning time, path
   length, duration, least normalised FAC, least speed.
2. **The sweep**: the study machinery (:func:`planners.studies.runner.run_study`, in process)
   on ``--pairs`` seeded start/goal pairs (``--pairs-seed``) of the default scenario
   (paper_base_1, its contact model), the search with the ``fac`` metric, once with reversing
   on and once with ``reverse = false`` in the study's ``[planner]``, the same pairs: reach
   rate, median planning and first-path time, how many pairs changed outcome and how many
   paths reverse at all. ``--time-limit`` and ``--max-expansions`` bound each plan (default:
   the scenario's 10 s, no budget: the study's defaults); ``--out DIR`` keeps both studies
   (``DIR/reverse``, ``DIR/forward``) and resumes them.

Timings are of this machine at this moment. Not a test: the numbers the reverse-driving issue
quotes.
"""

from __future__ import annotations

import json
import math
import pathlib
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

import planners
from mm_fac.motion.state import State
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import default_grid, stability_map
from mm_fac.trajectory import Trajectory
from mm_fac.world.spec import parse_terrain
from planners.algorithms.config import PlannerConfig
from planners.studies.definition import study_from_dict
from planners.studies.runner import run_study

TERRAIN = "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"
"""paper_base_1's terrain, the default study's."""

UPHILL = State(-1.2, -math.pi - 1.2, math.radians(45.0))
"""At rest facing straight up the slope (the steepest ascent there is along 45 deg, 24 deg)."""

DOWNHILL_GOAL = (-math.pi, -2.0 * math.pi)
"""The valley floor behind :data:`UPHILL`, 2.7 m down the slope."""


def max_stable_vdot(state: State = UPHILL, terrain_spec: str = TERRAIN) -> float:
    """The largest ``vdot`` [m/s^2] over the FAC grid's stable points at ``state`` (-inf: none)."""
    robot = load_robot("paper", with_arm=False, visuals=False)
    grid = default_grid(robot)
    smap = stability_map(robot, parse_terrain(terrain_spec), state, PlannerConfig().contact)
    points = np.stack([a.ravel() for a in np.meshgrid(*grid.axes, indexing="ij")], axis=1)
    stable = points[np.all(points @ smap.G.T <= smap.h, axis=1)]
    return float(stable[:, 0].max()) if stable.shape[0] else -math.inf


def uphill(time_limit: float = 10.0) -> list[dict[str, Any]]:
    """The uphill start planned with reversing on and off (module docstring, 1)."""
    robot, terrain = load_robot("paper", with_arm=False, visuals=False), parse_terrain(TERRAIN)
    rows = []
    for label, reverse in (("reverse", None), ("forward only", False)):
        config = PlannerConfig(reverse=reverse, time_limit=time_limit)
        began = time.perf_counter()
        trajectory = planners.plan(robot, terrain, UPHILL, DOWNHILL_GOAL, config)
        rows.append({
            "label": label, "status": trajectory.status,
            "v_min": trajectory.metadata["planner_config"]["v_min"],
            "planning_seconds": time.perf_counter() - began,
            "first_path_seconds": _first_path(trajectory),
            "path_length": trajectory.path_length, "duration": trajectory.duration,
            "min_normalized_fac": float(trajectory.normalized_fac.min()),
            "min_v": float(trajectory.v.min()), "message": trajectory.metadata["message"]})
    return rows


def _first_path(trajectory: Trajectory) -> float | None:
    solutions = trajectory.metadata.get("solutions") or []
    return float(solutions[0]["seconds"]) if solutions else None


def sweep(pairs: int = 30, seed: int = 0, time_limit: float | None = None,
          max_expansions: int | None = None, out: str | None = None, quiet: bool = True
          ) -> dict[str, Any]:
    """The seeded sweep with reversing on and off (module docstring, 2)."""
    runs: dict[str, list[dict[str, Any]]] = {}
    for label, planner in (("reverse", {}), ("forward only", {"reverse": False})):
        data: dict[str, Any] = {"name": "reverse_survey", "scenario": "paper_base_1",
                                "planners": ["search"], "metrics": ["fac"],
                                "pairs": {"count": pairs, "seed": seed}, "planner": planner}
        if time_limit is not None:
            data["time_limit"] = time_limit
        if max_expansions is not None:
            data["max_expansions"] = max_expansions
        folder = None if out is None else pathlib.Path(out) / label.split()[0]
        result = run_study(study_from_dict(data), folder, workers=1, quiet=quiet,
                           figures=False)
        rows = sorted(result.rows, key=lambda r: r["pair"])
        for row in rows:
            row["reverses"] = _reverses(folder, row)
        runs[label] = rows
    on, off = runs["reverse"], runs["forward only"]
    changed = [(a["pair"], a["status"], b["status"]) for a, b in zip(on, off, strict=True)
               if (a["status"] == "reached") != (b["status"] == "reached")]
    both = {a["pair"] for a, b in zip(on, off, strict=True)
            if a["status"] == b["status"] == "reached"}
    summary = {}
    for label, rows in runs.items():
        reached = [r for r in rows if r["status"] == "reached"]
        firsts = [r["first_path_seconds"] for r in reached if r["first_path_seconds"] is not None]
        common = [r for r in reached if r["pair"] in both]
        summary[label] = {
            "both_reached": len(common),
            "median_first_path_seconds_both": statistics.median(
                r["first_path_seconds"] for r in common) if common else None,
            "median_path_length_both": statistics.median(
                r["path_length"] for r in common) if common else None,
            "median_least_fac_both": statistics.median(
                r["min_normalized_fac"] for r in common) if common else None,
            "jobs": len(rows), "reached": len(reached),
            "reach_rate": len(reached) / len(rows) if rows else math.nan,
            "median_planning_seconds": statistics.median(r["planning_seconds"] for r in rows),
            "median_first_path_seconds": statistics.median(firsts) if firsts else None,
            "paths_reversing": sum(bool(r["reverses"]) for r in reached),
            "statuses": {s: sum(r["status"] == s for r in rows)
                         for s in sorted({r["status"] for r in rows})}}
    return {"pairs": pairs, "seed": seed, "time_limit": time_limit,
            "max_expansions": max_expansions, "summary": summary, "changed": changed,
            "rows": runs}


def _reverses(folder: pathlib.Path | None, row: dict[str, Any]) -> bool | None:
    """Whether the job's path has a state with ``v < 0`` (None: its trajectory was not kept)."""
    if folder is None or not row.get("trajectory"):
        return None
    return bool(Trajectory.load(folder / row["trajectory"]).v.min() < 0)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, int_at_least, positive_float

    parser = Parser(prog="python -m planners.tools.reverse_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--pairs", type=int_at_least("--pairs", 0), default=30,
                        help="start/goal pairs of the sweep, 0: none (default: 30)")
    parser.add_argument("--pairs-seed", type=int_at_least("--pairs-seed", 0), default=0,
                        help="seed of the pairs' draw (default: 0)")
    parser.add_argument("--time-limit", type=positive_float("--time-limit"), default=None,
                        help="wall-clock limit of each plan [s] (default: the scenario's, 10)")
    parser.add_argument("--max-expansions", type=int_at_least("--max-expansions", 0),
                        default=None, help="node budget of each plan (default: none)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="keep both studies in DIR/reverse and DIR/forward (resumed; "
                             "default: nothing kept, no count of reversing paths)")
    add_json(parser)
    args = parser.parse_args(argv)
    steep = max_stable_vdot()
    start = uphill()
    swept = sweep(args.pairs, args.pairs_seed, args.time_limit, args.max_expansions,
                  args.out) if args.pairs else None
    if args.json:
        print(json.dumps({"max_stable_vdot": steep, "uphill": start, "sweep": swept}))
        return 0
    print(f"uphill start {UPHILL.x:.3f}, {UPHILL.y:.3f} m, heading 45 deg, at rest -> goal "
          f"{DOWNHILL_GOAL[0]:.3f}, {DOWNHILL_GOAL[1]:.3f} m; largest stable vdot "
          f"{steep:.3f} m/s^2")
    print(f"{'':<14}{'status':<11}{'v_min':>7}{'plan [s]':>10}{'1st [s]':>9}{'length [m]':>12}"
          f"{'duration [s]':>14}{'least FAC':>11}{'least v':>9}")
    for row in start:
        first = row["first_path_seconds"]
        print(f"{row['label']:<14}{row['status']:<11}{row['v_min']:>7.2f}"
              f"{row['planning_seconds']:>10.2f}{'-' if first is None else f'{first:.2f}':>9}"
              f"{row['path_length']:>12.2f}{row['duration']:>14.2f}"
              f"{row['min_normalized_fac']:>11.3f}{row['min_v']:>9.2f}")
    print(f"  forward only: {start[1]['message']}")
    if swept is None:
        return 0
    bound = (f"{swept['max_expansions']} expansions" if swept["max_expansions"] is not None
             else f"{swept['time_limit'] or 10:g} s")
    print(f"\nsweep: {swept['pairs']} pairs (seed {swept['seed']}) of paper_base_1, search, fac, "
          f"each plan within {bound}")
    print(f"{'':<14}{'reached':>9}{'rate':>7}{'median plan [s]':>17}{'median 1st [s]':>16}"
          f"{'reversing':>11}  statuses")
    for label, s in swept["summary"].items():
        first = s["median_first_path_seconds"]
        print(f"{label:<14}{s['reached']:>5}/{s['jobs']:<3}{s['reach_rate']:>7.2f}"
              f"{s['median_planning_seconds']:>17.2f}"
              f"{'-' if first is None else f'{first:.2f}':>16}"
              f"{'-' if args.out is None else s['paths_reversing']:>11}  {s['statuses']}")
    common = next(iter(swept["summary"].values()))["both_reached"]
    print(f"on the {common} pairs both reached, medians of the first path's time, the path's "
          "length and least normalised FAC:")
    for label, s in swept["summary"].items():
        if s["both_reached"]:
            print(f"{label:<14}{s['median_first_path_seconds_both']:>8.2f} s"
                  f"{s['median_path_length_both']:>8.2f} m{s['median_least_fac_both']:>8.3f}")
    print(f"pairs whose outcome changed: {len(swept['changed'])}"
          + "".join(f"\n  pair {p}: reverse {a}, forward only {b}"
                    for p, a, b in swept["changed"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
