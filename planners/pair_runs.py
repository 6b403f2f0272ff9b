"""The sweep's start/goal pairs planned by one algorithm: reached count and planning times.

``python -m planners.pair_runs [--planner ompl-rrt] [--pairs 10] [--seed 0] [--time-limit 10]
[--scenario paper_base_1] [--json] [--quiet]``

The pairs are the sweep's (:func:`planners.sweep.random_pairs`: the first ``n`` of any longer
draw with the same seed), the robot the base alone (arm ``none``) starting at rest, the
settings the scenario's with ``planner`` (any of :data:`planners.config.PLANNER_NAMES`, e.g.
an OMPL peer) and ``time_limit`` [s] changed. Prints one line per pair and the reached count
(or with ``--json`` the rows and the counts as one JSON object).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mm_fac.cli_args import Parser, finite_float, run_command
from mm_fac.errors import InputError
from planners.config import PLANNER_NAMES
from planners.runs import run_plan, summary
from planners.scenario import Scenario, load_scenario
from planners.sweep import random_pairs


def plan_pairs(scenario: Scenario, planner: str = "ompl-rrt", n_pairs: int = 10, seed: int = 0,
               time_limit: float | None = None, quiet: bool = True) -> list[dict[str, Any]]:
    """One row per pair: :func:`planners.runs.summary` plus ``pair``, ``start``, ``goal``.

    ``time_limit`` [s] None keeps the scenario's.
    """
    if n_pairs < 1:
        raise InputError(f"plan_pairs needs at least one pair, got {n_pairs!r}")
    changes: dict[str, Any] = {"planner": planner}
    if time_limit is not None:
        changes["time_limit"] = time_limit
    settings = scenario.with_planner(**changes)
    rows = []
    for i, (start, goal) in enumerate(random_pairs(int(n_pairs), int(seed))):
        variant = replace(settings, start=start, goal=goal, name=f"{scenario.name}_pair{i}")
        row = summary(planner, run_plan(variant, None, "none", quiet=quiet))
        row.update(pair=i, start=list(start), goal=list(goal))
        rows.append(row)
    return rows


def reach_counts(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts of :func:`plan_pairs`' rows: pairs, reached, statuses, planning seconds [s].

    Keys ``pairs``, ``reached``, ``statuses`` (status -> runs), ``planning_seconds`` (``mean``,
    ``max``) and ``mean_planning_seconds_reached`` (None if none reached).
    """
    seconds = [r["planning_seconds"] for r in rows]
    reached = [r["planning_seconds"] for r in rows if r["status"] == "reached"]
    return {"pairs": len(rows), "reached": len(reached),
            "statuses": {s: sum(r["status"] == s for r in rows)
                         for s in sorted({r["status"] for r in rows})},
            "planning_seconds": {"mean": float(np.mean(seconds)), "max": float(np.max(seconds))},
            "mean_planning_seconds_reached": float(np.mean(reached)) if reached else None}


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry; returns the exit code (2 for bad input, 130 for Ctrl-C)."""
    parser = Parser(prog="python -m planners.pair_runs", description=__doc__.splitlines()[0])
    parser.add_argument("--planner", choices=PLANNER_NAMES, default="ompl-rrt",
                        help="the algorithm (default: %(default)s)")
    parser.add_argument("--pairs", type=int, default=10, help="pairs (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the pairs (default: %(default)s)")
    parser.add_argument("--time-limit", type=finite_float("--time-limit"), default=10.0,
                        help="planning time per pair [s] (default: %(default)s)")
    parser.add_argument("--scenario", default="paper_base_1",
                        help="a shipped scenario or a .toml file (default: %(default)s)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)

    def run() -> int:
        scenario = load_scenario(args.scenario)
        rows = plan_pairs(scenario, args.planner, args.pairs, args.seed, args.time_limit,
                          args.quiet)
        counts = reach_counts(rows)
        if args.json:
            print(json.dumps({"scenario": scenario.name, "planner": args.planner,
                              "time_limit": args.time_limit, **counts, "rows": rows}))
            return 0
        for r in rows:
            print(f"pair {r['pair']:>3}  {r['status']:<12} {r['steps']:>4} steps  "
                  f"{r['planning_seconds']:6.1f} s  min FAC {r['min_normalized_fac']:.3f}")
        print(f"{args.planner} on {scenario.name}: reached {counts['reached']} of "
              f"{counts['pairs']} pairs ({args.time_limit:g} s each; statuses "
              f"{counts['statuses']})")
        return 0

    return run_command(parser.prog, run)


if __name__ == "__main__":
    raise SystemExit(main())
