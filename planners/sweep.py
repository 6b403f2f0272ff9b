"""An honest sweep: random start/goal pairs, every planner, aggregate statistics.

``python -m planners.sweep [--pairs 30] [--seed 0] [--scenario paper_base_1] [--out DIR]``

Draws seeded random start/goal pairs (at least ``min_distance`` apart, random start heading)
in the scenario's workspace, plans each pair with the ``fac``, ``distance`` and ``tipover``
metrics, and reports per planner: reach rate, mean path length (reached runs), min
normalised FAC, min normalised tip-over margin; plus the share of pairs where ``fac`` keeps a
higher minimum FAC than ``distance`` and where ``tipover`` trajectories hit FAC 0 (the
paper's claims in sections 6.1-6.4).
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

from planners.runs import run_plan, summary
from planners.scenario import Scenario, load_scenario

PLANNERS = ("fac", "distance", "tipover")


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
    """Run the sweep; returns per-run rows and the aggregate statistics."""
    rows: list[dict[str, Any]] = []
    began = time.perf_counter()
    for i, (start, goal) in enumerate(random_pairs(n_pairs, seed)):
        variant = replace(scenario, start=start, goal=goal, name=f"{scenario.name}_pair{i}")
        for planner in PLANNERS:
            row = summary(planner, run_plan(variant, planner, "none", quiet=quiet))
            row.update(pair=i, start=list(start), goal=list(goal))
            rows.append(row)
    return {"rows": rows, "aggregate": aggregate(rows, n_pairs),
            "seconds": time.perf_counter() - began, "scenario": scenario.name,
            "terrain": scenario.terrain_spec, "pairs": n_pairs, "seed": seed}


def aggregate(rows: list[dict[str, Any]], n_pairs: int) -> dict[str, Any]:
    """Statistics per planner and the paper's pairwise claims."""
    by = {p: [r for r in rows if r["label"] == p] for p in PLANNERS}
    out: dict[str, Any] = {}
    for planner, runs in by.items():
        reached = [r for r in runs if r["status"] == "reached"]
        out[planner] = {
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
    out["share_fac_beats_distance_on_min_fac"] = float(np.mean(
        [fac_min[p] > dist_min[p] for p in pairs]))
    out["share_fac_ties_distance_on_min_fac"] = float(np.mean(
        [fac_min[p] == dist_min[p] for p in pairs]))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    parser = argparse.ArgumentParser(prog="python -m planners.sweep", description=__doc__)
    parser.add_argument("--pairs", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenario", default="paper_base_1",
                        help="terrain, robot and planner settings to use (default: %(default)s)")
    parser.add_argument("--out", default=None, help="write sweep.json into this folder")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    result = sweep(load_scenario(args.scenario), args.pairs, args.seed, args.quiet)
    if args.out:
        folder = pathlib.Path(args.out)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "rows"}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
