"""An honest sweep: random start/goal pairs, every metric, aggregate statistics.

``python -m planners.sweep [--pairs 30] [--seed 0] [--scenario paper_base_1] [--out DIR]
[--json] [--quiet]``

Draws seeded random start/goal pairs (at least ``min_distance`` apart, random start heading)
in the scenario's workspace, plans each pair (the base alone) with the incremental planner
and each node-selection metric of :data:`SWEEP_METRICS` (``fac``, ``distance``, ``tipover``),
and reports per metric: reach rate, mean path length (reached runs), min normalised FAC, min
normalised tip-over margin; plus the share of pairs where ``fac`` keeps a higher minimum FAC
than ``distance`` and where ``tipover`` trajectories hit FAC 0 (the paper's claims in
sections 6.1-6.4).

Prints a table (or with ``--json`` the result without its per-run rows); ``--out DIR``
writes everything, rows included, to ``DIR/sweep.json`` (atomically). Bad input (``--pairs
0``, an unknown ``--scenario``) is a one-line error with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mm_fac.cli_args import Parser, run_command
from mm_fac.errors import InputError
from mm_fac.files import write_text_atomic
from planners.metrics import METRICS
from planners.runs import run_plan, summary
from planners.scenario import Scenario, load_scenario

SWEEP_METRICS: tuple[str, ...] = tuple(METRICS)
"""The node-selection metrics each pair is planned with (:data:`planners.metrics.METRICS`
order: ``fac``, ``distance``, ``tipover``); the pairwise claims need ``fac`` and
``distance``."""

def random_pairs(n: int, seed: int, half_width: float = 5.0, min_distance: float = 6.0
                 ) -> list[tuple[tuple[float, float, float], tuple[float, float]]]:
    """``n`` seeded (start (x, y, heading), goal (x, y)) pairs in ``[-w, w]^2``."""
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < n:
        start, goal = rng.uniform(-half_width, half_width, 2), rng.uniform(-half_width,
                                                                          half_width, 2)
        if np.linalg.norm(goal - start) < min_distance:
            continue
        pairs.append(((float(start[0]), float(start[1]), float(rng.uniform(-np.pi, np.pi))),
                      (float(goal[0]), float(goal[1]))))
    return pairs


def sweep(scenario: Scenario, n_pairs: int = 30, seed: int = 0, quiet: bool = True
          ) -> dict[str, Any]:
    """Run the sweep; returns per-run rows and the aggregate statistics (see :func:`aggregate`).

    Each row is :func:`planners.runs.summary` of one run (``label`` and ``metric`` the metric's
    name, ``planner`` ``"incremental"``) plus ``pair``, ``start`` and ``goal``.
    """
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, int | np.integer) or n_pairs < 1:
        raise InputError(f"the sweep needs at least one start/goal pair, got {n_pairs!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"the sweep's seed must be an integer >= 0, got {seed!r}")
    rows: list[dict[str, Any]] = []
    began = time.perf_counter()
    for i, (start, goal) in enumerate(random_pairs(int(n_pairs), int(seed))):
        variant = replace(scenario, start=start, goal=goal, name=f"{scenario.name}_pair{i}")
        for metric in SWEEP_METRICS:
            row = summary(metric, run_plan(variant, metric, "none", quiet=quiet))
            row.update(pair=i, start=list(start), goal=list(goal))
            rows.append(row)
    algorithms = sorted({str(r["planner"]) for r in rows})  # "incremental"
    return {"planner": algorithms[0] if len(algorithms) == 1 else algorithms,
            "metrics": list(SWEEP_METRICS), "rows": rows,
            "aggregate": aggregate(rows, int(n_pairs)),
            "seconds": time.perf_counter() - began, "scenario": scenario.name,
            "terrain": scenario.terrain_spec, "pairs": int(n_pairs), "seed": int(seed)}


def aggregate(rows: list[dict[str, Any]], n_pairs: int) -> dict[str, Any]:
    """Statistics per metric and the paper's pairwise claims.

    ``{"by_metric": {metric: {"reach_rate", "mean_path_length_reached" (None if no run
    reached), "mean_min_normalized_fac", "share_hitting_fac_0", "mean_min_normalized_tipover",
    "statuses", "mean_planning_seconds", "mean_seconds_per_step"}},
    "share_fac_beats_distance_on_min_fac", "share_fac_ties_distance_on_min_fac"}``, rows
    grouped by their ``metric``.
    """
    by = {m: [r for r in rows if r["metric"] == m] for m in SWEEP_METRICS}
    empty = [m for m, runs in by.items() if not runs]
    if empty or n_pairs < 1:
        raise InputError(f"no sweep rows for metric(s) {empty} (pairs: {n_pairs})")
    by_metric: dict[str, Any] = {}
    for metric, runs in by.items():
        reached = [r for r in runs if r["status"] == "reached"]
        by_metric[metric] = {
            "reach_rate": len(reached) / len(runs),
            "mean_path_length_reached": float(np.mean([r["path_length"] for r in reached]))
            if reached else None,
            "mean_min_normalized_fac": float(np.mean([r["min_normalized_fac"] for r in runs])),
            "share_hitting_fac_0": float(np.mean([r["min_normalized_fac"] == 0 for r in runs])),
            "mean_min_normalized_tipover": float(np.mean([r["min_normalized_tipover"]
                                                          for r in runs])),
            "statuses": {s: sum(r["status"] == s for r in runs) for s in sorted(
                {r["status"] for r in runs})},
            "mean_planning_seconds": float(np.mean([r["planning_seconds"] for r in runs])),
            "mean_seconds_per_step": float(np.sum([r["planning_seconds"] for r in runs])
                                           / max(1, np.sum([r["steps"] for r in runs]))),
        }
    pairs = range(n_pairs)
    fac_min = {r["pair"]: r["min_normalized_fac"] for r in by["fac"]}
    dist_min = {r["pair"]: r["min_normalized_fac"] for r in by["distance"]}
    return {
        "by_metric": by_metric,
        "share_fac_beats_distance_on_min_fac": float(np.mean(
            [fac_min[p] > dist_min[p] for p in pairs])),
        "share_fac_ties_distance_on_min_fac": float(np.mean(
            [fac_min[p] == dist_min[p] for p in pairs])),
    }


def format_table(result: dict[str, Any]) -> str:
    """The readable summary :func:`main` prints: one line per metric, then the claims."""
    agg = result["aggregate"]

    def number(value: float | None, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    lines = [f"{result['scenario']} ({result['terrain']}): {result['pairs']} pairs, seed "
             f"{result['seed']}, {result['planner']} planner, {result['seconds']:.1f} s",
             f"{'metric':<10}{'reached':>9}{'path m':>9}{'minFAC':>9}{'FAC 0':>8}"
             f"{'minTip':>9}{'plan s':>9}  statuses"]
    for metric, stats in agg["by_metric"].items():
        statuses = ", ".join(f"{k} {v}" for k, v in stats["statuses"].items())
        lines.append(f"{metric:<10}{stats['reach_rate']:>9.0%}"
                     f"{number(stats['mean_path_length_reached'], '.2f'):>9}"
                     f"{stats['mean_min_normalized_fac']:>9.3f}"
                     f"{stats['share_hitting_fac_0']:>8.0%}"
                     f"{stats['mean_min_normalized_tipover']:>9.3f}"
                     f"{stats['mean_planning_seconds']:>9.1f}  {statuses}")
    lines.append(f"fac keeps a higher min FAC than distance on "
                 f"{agg['share_fac_beats_distance_on_min_fac']:.0%} of the pairs, the same on "
                 f"{agg['share_fac_ties_distance_on_min_fac']:.0%}")
    return "\n".join(lines)


def _int_at_least(name: str, minimum: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {value}")
        return value

    parse.__name__ = name
    return parse


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry; returns the exit code (2 for bad input, 130 for Ctrl-C)."""
    parser = Parser(prog="python -m planners.sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=_int_at_least("--pairs", 1), default=30,
                        help="random start/goal pairs (default: %(default)s)")
    parser.add_argument("--seed", type=_int_at_least("--seed", 0), default=0,
                        help="seed of the pairs (default: %(default)s)")
    parser.add_argument("--scenario", default="paper_base_1",
                        help="terrain, robot and planner settings to use: a shipped name or a "
                             ".toml file (default: %(default)s)")
    parser.add_argument("--out", default=None, help="write sweep.json into this folder")
    parser.add_argument("--json", action="store_true",
                        help="print the result (without the per-run rows) as one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)

    def run() -> int:
        scenario = load_scenario(args.scenario)
        folder = pathlib.Path(args.out) if args.out else None
        if folder is not None and folder.exists() and not folder.is_dir():
            raise InputError(f"--out {args.out!r} exists and is not a folder")
        result = sweep(scenario, args.pairs, args.seed, args.quiet)
        written = None if folder is None else write_text_atomic(
            folder / "sweep.json", json.dumps(result, indent=2) + "\n")
        if args.json:
            print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=2))
            return 0
        print(format_table(result))
        if written is not None:
            print(f"wrote {written}")
        return 0

    return run_command(parser.prog, run)

if __name__ == "__main__":
    raise SystemExit(main())
