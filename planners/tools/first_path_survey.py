"""First paths on the seeded sweep: ``python -m planners.tools.first_path_survey [--json]``.

The search (default settings but ``first_solution``: it stops at its first path) on the
``--pairs`` seeded start/goal pairs (``--pairs-seed``,
:func:`planners.studies.definition.random_pairs`) of the default study's scenario,
``paper_base_1`` (the paper's base on its sinusoid, rho 0.7), with the default contact model
unless ``--contact-model`` says otherwise: per pair the status,
the wall time to the first path [s], the expansions, the children measured and the cost-to-go
cells tested; then the median and the 95th percentile of the time over every pair (a pair
without a path counts at its time, the budget ``--time-limit``, default 30 s).

``--eager`` measures the search as it was before the lazy evaluation of children
(``lazy = false``); ``--guide-cell`` sets the cost-to-go's cell [m] (0: none);
``--map-spacing S`` plans on the sinusoid sampled as an elevation map of ``S`` [m] cells over
the pairs' square and 4 m around it (:class:`mm_fac.world.elevation_map.ElevationMap`, its
quintic spline: what a survey DEM or a mission's seen map gives the planner). Timings are of
this machine at this moment.
Not a test: the numbers the field issue quotes.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

import planners
from mm_fac.motion.state import State
from planners.experiments.scenario import load_scenario
from planners.studies.definition import random_pairs

SCENARIO = "paper_base_1"
"""The default study's scenario: the sweep's robot, terrain and friction."""


def sampled(terrain: Any, spacing: float, half_width: float = 9.0) -> Any:
    """``terrain`` as an elevation map of ``spacing`` [m] cells over ``[-w, w]^2``."""
    from mm_fac.world.elevation_map import ElevationMap

    nodes = np.arange(-half_width, half_width + spacing / 2, spacing)
    return ElevationMap(terrain.height(*np.meshgrid(nodes, nodes)), spacing=(spacing, spacing),
                        origin=(-half_width, -half_width))


def survey(pairs: int = 30, seed: int = 0, contact_model: str | None = None,
           time_limit: float = 30.0, lazy: bool = True, guide_cell: float | None = None,
           quiet: bool = True, map_spacing: float | None = None) -> dict[str, Any]:
    """First-path times of the sweep (module docstring)."""
    scenario = load_scenario(SCENARIO)
    robot, terrain = scenario.robot(), scenario.terrain()
    if map_spacing:
        terrain = sampled(terrain, map_spacing)
    contact = dataclasses.replace(scenario.planner.contact,
                                  name=contact_model or planners.PlannerConfig().contact.name)
    changes: dict[str, Any] = {"contact": contact, "first_solution": True,
                               "time_limit": time_limit, "lazy": lazy}
    if guide_cell is not None:
        changes["guide_cell"] = guide_cell
    config = dataclasses.replace(scenario.planner, **changes)
    rows = []
    for k, (start, goal) in enumerate(random_pairs(pairs, seed)):
        began = time.perf_counter()
        trajectory = planners.plan(robot, terrain, State(*start), goal, config)
        seconds = time.perf_counter() - began
        search = trajectory.metadata["search"]
        rows.append({"pair": k, "status": trajectory.status, "seconds": seconds,
                     "expansions": search["expansions"], "measured": search.get("evaluated"),
                     "guide_cells": trajectory.metadata.get("guide_cells"),
                     "guide_maps": trajectory.metadata.get("guide_maps"),
                     "path_length": trajectory.path_length,
                     "min_normalized_fac": float(trajectory.normalized_fac.min())})
        if not quiet:
            print(f"pair {k:2d}: {trajectory.status:9s} {seconds:6.2f} s", flush=True)
    times = [r["seconds"] for r in rows]
    return {"pairs": pairs, "seed": seed, "contact_model": contact.name,
            "map_spacing": map_spacing,
            "lazy": config.lazy,
            "guide_cell": config.guide_cell, "time_limit": time_limit,
            "reached": sum(r["status"] == "reached" for r in rows),
            "median_seconds": statistics.median(times) if times else None,
            "p95_seconds": float(np.percentile(times, 95)) if times else None,
            "max_seconds": max(times) if times else None, "rows": rows}


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, int_at_least, positive_float

    parser = Parser(prog="python -m planners.tools.first_path_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--pairs", type=int_at_least("--pairs", 1), default=30)
    parser.add_argument("--pairs-seed", type=int_at_least("--pairs-seed", 0), default=0)
    parser.add_argument("--contact-model", default=None,
                        help="contact model (default: the default model)")
    parser.add_argument("--time-limit", type=positive_float("--time-limit"), default=30.0)
    parser.add_argument("--guide-cell", type=positive_float("--guide-cell", allow_zero=True),
                        default=None, help="cost-to-go cell [m], 0: none (default: the "
                        "planner's)")
    parser.add_argument("--map-spacing", type=positive_float("--map-spacing"), default=None,
                        help="plan on the sinusoid sampled as an elevation map of this cell "
                        "[m] (default: the sinusoid itself)")
    parser.add_argument("--eager", action="store_true",
                        help="measure every child as it is expanded (lazy = false)")
    add_json(parser)
    args = parser.parse_args(argv)
    result = survey(args.pairs, args.pairs_seed, args.contact_model, args.time_limit,
                    not args.eager, args.guide_cell, quiet=args.json,
                    map_spacing=args.map_spacing)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{result['contact_model']}, lazy {result['lazy']}, "
          + (f"map of {result['map_spacing']} m cells, " if result["map_spacing"] else "")
          + f"guide cell "
          f"{result['guide_cell']} m: reached {result['reached']}/{result['pairs']}, first "
          f"path median {result['median_seconds']:.3f} s, 95th percentile "
          f"{result['p95_seconds']:.3f} s, max {result['max_seconds']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
