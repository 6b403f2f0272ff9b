"""``mm-fac retime``: the fastest stable timing of a planned trajectory's path.

Writes ``--out RETIMED.npz`` (an existing file is refused without ``--overwrite``). ``--json``
prints one object with the keys ``duration_before``, ``duration_after`` [s], ``status``,
``solve_seconds``, ``iterations``, ``tightest_constraint``, ``binds_from_s``, ``binds_to_s``,
``binding_fraction``, ``out`` (and ``toppra_duration``, ``toppra_ratio`` with ``--check
toppra``; ``figure`` with ``--figure``; ``notes``).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from planners.cli.options import (
    add_json,
    add_out,
    add_path_limits,
    check_out_file,
    end_speed,
    int_or_auto,
    positive_float,
    print_json,
)


def register(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``retime`` sub-command to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "retime", help="fastest timing of a trajectory's path within the stability constraints")
    parser.add_argument("run_file", metavar="RUN.npz", help="planned trajectory file")
    add_out(parser, "the re-timed trajectory file (.npz)", "RETIMED.npz")
    add_path_limits(parser)
    parser.add_argument("--max-heading-rate-deg", type=positive_float("--max-heading-rate-deg"),
                        default=None, metavar="DEG/S",
                        help="limit on |heading rate| [deg/s] (default: none)")
    parser.add_argument("--max-vdot", type=positive_float("--max-vdot"), default=None,
                        metavar="M/S^2", help="limit on |vdot| [m/s^2] (default: none)")
    parser.add_argument("--samples", type=int_or_auto("--samples", 3), default="auto",
                        metavar="N|auto",
                        help="path samples, or auto: 4 per planned step, at least 100 "
                             "(default: %(default)s)")
    parser.add_argument("--parameter", choices=("arclength", "time"), default="arclength",
                        help="path parameter s (default: %(default)s)")
    for end in ("start", "end"):
        parser.add_argument(f"--{end}-speed", type=end_speed(f"--{end}-speed"), default="auto",
                            metavar="auto|original|rest|free|SPEED",
                            help=f"path speed at the {end}: auto (the planned one if feasible, "
                                 "else the nearest feasible) | original (planned, error if "
                                 "infeasible) | rest | free | a speed ds/dt >= 0 [m/s along "
                                 "the arclength, 1 along time] (default: auto)")
    parser.add_argument("--check", choices=("toppra",), default=None,
                        help="cross-check the optimum with TOPP-RA (durations within 1 %%)")
    parser.add_argument("--figure", default=None, metavar="PNG",
                        help="also save sd(s) against its limits and the constraint margins "
                             "(an existing one is refused without --overwrite)")
    add_json(parser)
    parser.set_defaults(run=_cmd_retime)
    return parser


def _cmd_retime(args: argparse.Namespace) -> int:
    from mm_fac import timescaling
    from mm_fac.trajectory import Trajectory

    out = check_out_file(args.out, args.overwrite, (".npz",))
    if args.figure:
        check_out_file(args.figure, args.overwrite, (".png",), "--figure")
    planned = Trajectory.load(args.run_file)
    limits = timescaling.Limits(
        min_normal=args.min_normal, friction_scale=args.friction_scale,
        max_speed=args.max_speed, max_vdot=args.max_vdot,
        max_heading_rate=None if args.max_heading_rate_deg is None
        else math.radians(args.max_heading_rate_deg))
    result = timescaling.retime(
        planned, n_grid=args.samples, parameter=args.parameter, limits=limits,
        start=args.start_speed, end=args.end_speed, check=args.check, failure_dir=out.parent,
        source=str(args.run_file))
    result.trajectory.save(out, overwrite=args.overwrite)
    figure = None
    if args.figure:
        from mm_fac.viz.figures.retime import plot_retime

        figure = str(plot_retime(result, args.figure))
    tight = result.tightest()
    payload: dict[str, Any] = {
        "duration_before": result.original_duration,
        "duration_after": result.solution.duration,
        "status": result.solution.status,
        "solve_seconds": result.solution.solve_seconds,
        "iterations": result.solution.stats.get("iterations"),
        "tightest_constraint": tight["name"],
        "binds_from_s": tight["s_first"],
        "binds_to_s": tight["s_last"],
        "binding_fraction": tight["fraction"],
        "out": str(out),
    }
    if result.toppra is not None:
        payload["toppra_duration"] = result.toppra.duration
        payload["toppra_ratio"] = result.solution.duration / result.toppra.duration
    if figure:
        payload["figure"] = figure
    if result.notes:
        payload["notes"] = list(result.notes)
    if args.json:
        print_json(payload)
        return 0
    unit = "m" if args.parameter == "arclength" else "s"
    print(f"path       {planned.path_length:.3f} m, {result.problem.n_points} path samples "
          f"({args.parameter})")
    print(f"duration   {result.original_duration:.4f} s planned -> "
          f"{result.solution.duration:.4f} s re-timed "
          f"({result.solution.status}, {result.solution.stats.get('iterations')} IPOPT "
          f"iterations, {result.solution.solve_seconds:.3f} s)")
    if result.toppra is not None:
        print(f"TOPP-RA    {result.toppra.duration:.4f} s "
              f"(ratio {payload['toppra_ratio']:.6f})")
    print(f"tightest   {tight['name']}: binds at {tight['count']} of "
          f"{result.problem.n_points} path samples, s in [{tight['s_first']:.3f}, "
          f"{tight['s_last']:.3f}] {unit}")
    for note in result.notes:
        print(f"note       {note}")
    print(f"written    {out}" + (f"; figure {figure}" if figure else ""))
    return 0
