"""Cost and effect of ``terrain_sigma``: ``python -m planners.tools.terrain_sigma_survey [--json]``.

On a small synthetic map with a variance layer (8 m x 6 m at 0.1 m: the paper's sinusoid at
half its amplitude; ``sigma`` 0.01 m everywhere but a poorly seen patch of up to ``--patch-sigma``
m across the straight line from start to goal), the search plans the paper's base from
(1.5, 3) to (6.5, 3) at ``terrain_sigma = 0`` and at ``--sigma K`` (default 2), one after the
other in this process after a warm-up plan (numba's kernels compile on the first), each
bounded by ``--max-expansions`` (first path). It prints per run
the status, expansions, wall time [s], time per expansion [ms] and the least normalised FAC
along the path, and the ratios K / 0 of the wall time and of the time per expansion; then the
K = 0 path's states judged at K (the least of the three grounds' FAC; never above the map's).

Not a test: the times depend on the machine.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac.motion.state import State
from mm_fac.robot.model import load_robot
from mm_fac.world.elevation_map import ElevationMap
from planners.algorithms.config import PlannerConfig
from planners.algorithms.dispatch import plan
from planners.algorithms.expansion import Evaluator

START, GOAL = State(1.5, 3.0, 0.0), (6.5, 3.0)
CELL = 0.1


def survey_map(patch_sigma: float = 0.15) -> ElevationMap:
    """The survey's map: heights [m], ``sigma`` 0.01 m plus a Gaussian patch of ``patch_sigma``."""
    xs, ys = np.arange(81) * CELL, np.arange(61) * CELL
    gx, gy = np.meshgrid(xs, ys)
    heights = 0.15 * np.sin(0.5 * gx) + 0.15 * np.cos(0.5 * gy)
    sigma = 0.01 + patch_sigma * np.exp(-((gx - 4.0) ** 2 + (gy - 3.3) ** 2) / (2 * 0.4 ** 2))
    return ElevationMap(heights, CELL, (0.0, 0.0), variance=sigma ** 2)


def survey(k: float = 2.0, max_expansions: int = 40, patch_sigma: float = 0.15
           ) -> dict[str, Any]:
    """Both runs and their ratios (see the module)."""
    robot = load_robot("paper", with_arm=False, visuals=False)
    plan(robot, survey_map(patch_sigma), START, GOAL, PlannerConfig(  # warm-up: numba, CasADi
        max_expansions=2, time_limit=600.0, first_solution=True))
    terrain = survey_map(patch_sigma)  # a fresh map: the K run builds its envelopes
    runs: dict[str, dict[str, Any]] = {}
    paths = {}
    for label, sigma in (("k0", 0.0), ("k", k)):
        config = PlannerConfig(max_expansions=max_expansions, time_limit=600.0,
                               first_solution=True, terrain_sigma=sigma)
        began = time.perf_counter()
        trajectory = plan(robot, terrain, START, GOAL, config)
        seconds = time.perf_counter() - began
        expansions = int(trajectory.metadata["search"]["expansions"])
        paths[label] = trajectory
        runs[label] = {"terrain_sigma": sigma, "status": trajectory.status,
                       "expansions": expansions, "seconds": seconds,
                       "ms_per_expansion": 1e3 * seconds / max(expansions, 1),
                       "min_normalized_fac": float(np.min(trajectory.normalized_fac))}
    judge = Evaluator(robot, terrain, GOAL, PlannerConfig(terrain_sigma=k), always_count=True,
                      surface=False)
    nominal = paths["k0"]
    at_k = [judge.child(State(x, y, h, v, r)).normalized_fac for x, y, h, v, r in zip(
        nominal.x, nominal.y, nominal.heading, nominal.v, nominal.heading_rate, strict=True)]
    return {"runs": runs, "k": k, "max_expansions": max_expansions,
            "patch_sigma_m": patch_sigma,
            "ratio_seconds": runs["k"]["seconds"] / runs["k0"]["seconds"],
            "ratio_ms_per_expansion": (runs["k"]["ms_per_expansion"]
                                       / runs["k0"]["ms_per_expansion"]),
            "k0_path_min_normalized_fac_at_0": float(np.min(nominal.normalized_fac)),
            "k0_path_min_normalized_fac_at_k": float(np.min(at_k))}


def main(argv: Sequence[str] | None = None) -> int:
    """Print the survey (a table, or JSON with ``--json``)."""
    from planners.cli.options import Parser, add_json, int_at_least, positive_float

    parser = Parser(prog="python -m planners.tools.terrain_sigma_survey",
                    description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--sigma", type=positive_float("--sigma"), default=2.0,
                        help="K, standard deviations (default 2)")
    parser.add_argument("--max-expansions", type=int_at_least("--max-expansions", 1),
                        default=40, help="node budget of each plan (default 40)")
    parser.add_argument("--patch-sigma", type=positive_float("--patch-sigma", allow_zero=True),
                        default=0.15, help="peak sigma of the poorly seen patch [m] (0.15)")
    add_json(parser)
    args = parser.parse_args(argv)
    result = survey(args.sigma, args.max_expansions, args.patch_sigma)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{'terrain_sigma':>14s}{'status':>10s}{'expansions':>12s}{'seconds':>10s}"
          f"{'ms/expansion':>14s}{'least FAC':>11s}")
    for run in result["runs"].values():
        print(f"{run['terrain_sigma']:14g}{run['status']:>10s}{run['expansions']:12d}"
              f"{run['seconds']:10.2f}{run['ms_per_expansion']:14.1f}"
              f"{run['min_normalized_fac']:11.4f}")
    print(f"ratio K={result['k']:g} / K=0: wall time {result['ratio_seconds']:.2f}, per "
          f"expansion {result['ratio_ms_per_expansion']:.2f}")
    print(f"the K=0 path's least normalised FAC: {result['k0_path_min_normalized_fac_at_0']:.4f}"
          f" on the map, {result['k0_path_min_normalized_fac_at_k']:.4f} judged at K="
          f"{result['k']:g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
