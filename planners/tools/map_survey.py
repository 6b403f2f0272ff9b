"""Cost of a real-size elevation map: ``python -m planners.tools.map_survey [--json]``.

Builds a ``--cells`` x ``--cells`` map (default 4000 x 4000 = 16 M cells at 0.05 m, a
200 m square) of a smooth synthetic surface, interpolated by lazily built patches
(:class:`mm_fac.world.elevation_map.ElevationMap`), and the 344 x 403 Jacksboro map
(``ElevationMap.from_jacksboro()``, one global spline). For each: construction time, the
tracemalloc peak of the construction [MB], the time of the first height query, and the
time per state of :func:`mm_fac.motion.posture.exact` with the paper base's wheels on a batch
of ``--states`` random states (first call, which builds patches and CasADi functions, and the
best of ``--repeats`` warm calls), then the large map's figures over Jacksboro's as ratios.

Not a test: the numbers of the patch interpolation change.
"""

from __future__ import annotations

import json
import time
import tracemalloc
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mm_fac.motion import posture
from mm_fac.robot.model import load_robot
from mm_fac.world.elevation_map import ElevationMap


def synthetic_heights(cells: int, step: float) -> np.ndarray:
    """A smooth ``cells`` x ``cells`` surface [m]: the paper's sinusoid plus a long wave."""
    xs = np.arange(cells) * step
    wave_x = 0.3 * np.sin(0.5 * xs)
    wave_y = 0.3 * np.cos(0.5 * xs)
    return wave_y[:, None] + wave_x[None, :] + 0.2 * np.sin(0.05 * xs)[None, :] * np.cos(
        0.04 * xs)[:, None]


def measure(build: Callable[[], ElevationMap], states: int, repeats: int,
            seed: int, box: float | None = None) -> dict[str, Any]:
    """Construction, first query and posture timings of the map ``build()`` makes.

    The states are drawn from the whole map (2 m from its edges), or from the centred square
    of side ``box`` [m].
    """
    tracemalloc.start()
    start = time.perf_counter()
    terrain = build()
    load = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    xmin, xmax, ymin, ymax = terrain.bounds
    start = time.perf_counter()
    terrain.height(0.5 * (xmin + xmax), 0.5 * (ymin + ymax))
    first = time.perf_counter() - start
    rng = np.random.default_rng(seed)
    margin = 2.0
    if box is not None:
        cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        xmin, xmax = max(xmin, cx - box / 2), min(xmax, cx + box / 2)
        ymin, ymax = max(ymin, cy - box / 2), min(ymax, cy + box / 2)
    x = rng.uniform(xmin + margin, xmax - margin, states)
    y = rng.uniform(ymin + margin, ymax - margin, states)
    heading = rng.uniform(-np.pi, np.pi, states)
    wheels = load_robot("paper", with_arm=False, visuals=False).wheels
    start = time.perf_counter()
    posture.exact(terrain, wheels, x, y, heading)
    cold = time.perf_counter() - start
    warm = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        posture.exact(terrain, wheels, x, y, heading)
        warm = min(warm, time.perf_counter() - start)
    return {"shape": list(terrain.shape), "cells": int(np.prod(terrain.shape)),
            "load_s": load, "load_peak_mb": peak / 1e6, "first_query_s": first,
            "posture_first_call_per_state_s": cold / states,
            "posture_per_state_s": warm / states}


def survey(cells: int, step: float, states: int, repeats: int, seed: int,
           box: float | None = None) -> dict[str, Any]:
    """The large map's and Jacksboro's measurements and their ratios (large / Jacksboro)."""
    heights = synthetic_heights(cells, step)
    large = measure(lambda: ElevationMap(heights, step), states, repeats, seed, box)
    jacksboro = measure(ElevationMap.from_jacksboro, states, repeats, seed)
    ratios = {key: large[key] / jacksboro[key] for key in large
              if key.endswith(("_s", "_mb"))}
    return {"large": large, "jacksboro": jacksboro, "ratio": ratios,
            "step_m": step, "box_m": box, "states": states, "repeats": repeats, "seed": seed}


def main(argv: Sequence[str] | None = None) -> int:
    """Print the survey (a table, or JSON with ``--json``)."""
    from planners.cli.options import Parser, add_json, int_at_least

    parser = Parser(prog="python -m planners.tools.map_survey",
                    description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--cells", type=int_at_least("--cells", 6), default=4000,
                        help="cells per side of the large map (default 4000)")
    parser.add_argument("--step", type=float, default=0.05, help="cell size [m] (0.05)")
    parser.add_argument("--states", type=int_at_least("--states", 1), default=200,
                        help="states per posture batch (default 200)")
    parser.add_argument("--repeats", type=int_at_least("--repeats", 1), default=3,
                        help="warm posture calls, the best is kept (default 3)")
    parser.add_argument("--seed", type=int_at_least("--seed", 0), default=0,
                        help="seed of the random states (default 0)")
    parser.add_argument("--box", type=float, default=None,
                        help="draw the large map's states from its centred square of this "
                             "side [m] (default: the whole map)")
    add_json(parser)
    args = parser.parse_args(argv)
    result = survey(args.cells, args.step, args.states, args.repeats, args.seed, args.box)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{'':34s}{'large':>14s}{'jacksboro':>14s}{'ratio':>10s}")
    for key in result["large"]:
        a, b = result["large"][key], result["jacksboro"][key]
        ratio = result["ratio"].get(key)
        tail = f"{ratio:10.3g}" if ratio is not None else ""
        print(f"{key:34s}{a!s:>14.14s}{b!s:>14.14s}{tail}" if isinstance(a, list) else
              f"{key:34s}{a:14.4g}{b:14.4g}{tail}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
