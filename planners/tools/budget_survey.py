"""The time budget at any distance: ``python -m planners.tools.budget_survey [--json]``.

The search (default :class:`~planners.algorithms.config.PlannerConfig`: 10 s) plans the
paper's bare base (``load_robot("paper", with_arm=False)``, the CLI's ``--arm none``) on
:data:`TERRAIN` from (0, 0) heading 0 to goals :data:`DISTANCES` metres away along x, each
plan in a child process of its own (so that one that never returns is stopped at ``--cap``
seconds and reported as such): the plan's wall time (``planners.plan`` called to returned,
recording included), status, ``stopped_by``, the guide's tested steps (``guide_cells``) and
seconds, and how far it got (the last state's progress towards the goal, the path's length,
the distance left), after a first plan to a goal :data:`WARM_UP` away that compiles numba's
kernels into its cache. Then the farthest goal through the command line, ``mm-fac plan ... --json``,
timed from the command's start to its exit (Python's start-up, the imports and writing the
trajectory included). ``--time-limit`` changes the budget of every plan.

Timings are of this machine at this moment. Not a test: the numbers issue 24 ("a time budget
that holds, at any distance") quotes, before and after the bounded guide.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from typing import Any

TERRAIN = "plane:slope_deg=5,dir_deg=0"
"""A 5 deg plane rising along x: every goal lies uphill, straight ahead."""

DISTANCES = (10.0, 100.0, 1000.0, 1e9)
"""Goal distances [m] along x from the start (0, 0)."""

WARM_UP = 1.0
"""Goal distance [m] of a first plan, not reported: numba compiles the kernels into its cache
(once per source folder), so that no row pays for it."""

CAP = 300.0
"""Default wall-clock cap [s] of each child process: a plan past it is reported as not
returning."""


def one(distance: float, time_limit: float | None = None) -> dict[str, Any]:
    """Plan to the goal ``distance`` [m] away in this process; the row (module docstring)."""
    import mm_fac as mf
    import planners
    from planners.algorithms.config import PlannerConfig

    robot = mf.load_robot("paper", with_arm=False, visuals=False)
    terrain = mf.parse_terrain(TERRAIN)
    config = PlannerConfig() if time_limit is None else PlannerConfig(time_limit=time_limit)
    start = mf.State(0.0, 0.0, 0.0)
    began = time.perf_counter()
    trajectory = planners.plan(robot, terrain, start, (distance, 0.0), config)
    seconds = time.perf_counter() - began
    meta = trajectory.metadata
    last_x, last_y = float(trajectory.x[-1]), float(trajectory.y[-1])
    return {"distance": distance, "seconds": seconds, "status": trajectory.status,
            "stopped_by": meta.get("stopped_by"),
            "planning_seconds": float(meta.get("planning_seconds", math.nan)),
            "guide_cells": meta.get("guide_cells"), "guide_seconds": meta.get("guide_seconds"),
            "progress": last_x, "path_length": trajectory.path_length,
            "left": math.hypot(distance - last_x, last_y),
            "expansions": meta.get("search", {}).get("expansions"), "returned": True}


def _child(distance: float, time_limit: float | None, cap: float) -> dict[str, Any]:
    """:func:`one` in a child process, stopped at ``cap`` [s]."""
    code = ("import json, sys; from planners.tools.budget_survey import one; "
            f"print(json.dumps(one({distance!r}, {time_limit!r})))")
    began = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=cap, check=True)
    except subprocess.TimeoutExpired:
        return {"distance": distance, "seconds": time.perf_counter() - began, "returned": False,
                "status": f"did not return within {cap:g} s"}
    row = json.loads(done.stdout.strip().splitlines()[-1])
    row["process_seconds"] = time.perf_counter() - began
    return row


def cli(distance: float, time_limit: float | None, cap: float) -> dict[str, Any]:
    """``mm-fac plan ... --arm none --json`` to the goal ``distance`` [m] away, timed to exit."""
    script = pathlib.Path(sys.executable).with_name("mm-fac")
    command = ([str(script)] if script.exists() else [
        sys.executable, "-c", "import sys; from planners.cli import main; sys.exit(main())"])
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "run.npz")
        command += ["plan", "--terrain", TERRAIN, "--start=0,0,0", f"--goal={distance!r},0",
                    "--arm", "none", "--quiet", "--json", "--out", out]
        if time_limit is not None:
            command += ["--time-limit", repr(time_limit)]
        began = time.perf_counter()
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=cap,
                                  check=True)
        except subprocess.TimeoutExpired:
            return {"distance": distance, "seconds": time.perf_counter() - began,
                    "returned": False, "status": f"did not return within {cap:g} s",
                    "command": " ".join(command)}
        seconds = time.perf_counter() - began
    payload = json.loads(done.stdout)
    return {"distance": distance, "seconds": seconds, "returned": True,
            "status": payload["status"], "planning_seconds": payload["planning_seconds"],
            "path_length": payload["path_length"], "message": payload["message"],
            "command": " ".join(command)}


def survey(time_limit: float | None = None, cap: float = CAP,
           distances: Sequence[float] = DISTANCES) -> dict[str, Any]:
    """Every distance through the API, the farthest through the CLI (module docstring)."""
    warm = _child(WARM_UP, None, cap)  # numba compiles (and caches) its kernels once, here
    rows = [_child(d, time_limit, cap) for d in distances]
    return {"terrain": TERRAIN, "time_limit": time_limit, "cap": cap, "rows": rows,
            "warm_up_seconds": warm["seconds"], "cli": cli(max(distances), time_limit, cap)}


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, positive_float

    parser = Parser(prog="python -m planners.tools.budget_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--time-limit", type=positive_float("--time-limit"), default=None,
                        help="wall-clock limit of each plan [s] (default: PlannerConfig's, 10)")
    parser.add_argument("--cap", type=positive_float("--cap"), default=CAP,
                        help=f"stop a plan's process after this many seconds [s] "
                             f"(default: {CAP:g})")
    add_json(parser)
    args = parser.parse_args(argv)
    result = survey(args.time_limit, args.cap)
    if args.json:
        print(json.dumps(result))
        return 0
    limit = "10" if args.time_limit is None else f"{args.time_limit:g}"
    print(f"search, paper base (no arm), {TERRAIN}, start (0, 0, 0), time limit {limit} s")
    print(f"{'goal [m]':>10}{'wall [s]':>10}  {'status':<12}{'stopped by':<14}{'guide cells':>12}"
          f"{'guide [s]':>10}{'got to x [m]':>14}{'path [m]':>10}{'expansions':>12}")
    for row in result["rows"]:
        if not row["returned"]:
            print(f"{row['distance']:>10.3g}{row['seconds']:>10.1f}  {row['status']}")
            continue
        print(f"{row['distance']:>10.3g}{row['seconds']:>10.2f}  {row['status']:<12}"
              f"{row['stopped_by'] or '-':<14}{row['guide_cells']:>12}"
              f"{row['guide_seconds']:>10.2f}{row['progress']:>14.2f}"
              f"{row['path_length']:>10.2f}{row['expansions'] or 0:>12}")
    print(f"(a first plan to a goal {WARM_UP:g} m away, compiling numba's kernels: "
          f"{result['warm_up_seconds']:.1f} s)")
    row = result["cli"]
    print(f"CLI, goal {row['distance']:.3g} m, start-up included: {row['seconds']:.2f} s, "
          + (f"{row['status']} (planning {row['planning_seconds']:.2f} s, path "
             f"{row['path_length']:.2f} m)" if row["returned"] else row["status"]))
    print(f"  {row['command']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
