"""``mm-fac retime``: the fastest stable timing of a planned trajectory's path.

Wired into :mod:`planners.cli.state_commands` by ``cli_retime.register(commands)``. ``--json`` prints one
object with the keys ``duration_before``, ``duration_after``, ``status``, ``solve_seconds``,
``tightest_constraint``, ``binds_from_s``, ``binds_to_s``, ``binding_fraction``, ``out``
(and ``toppra_duration``, ``toppra_ratio`` with ``--check toppra``; ``figure`` with
``--figure``).
"""

from __future__ import annotations

import argparse
import math
import pathlib
from typing import Any

from mm_fac.errors import InputError
from planners.cli.options import print_json


def positive_float(name: str, allow_zero: bool = False) -> Any:
    """An argparse type: a finite number > 0 (>= 0 with ``allow_zero``), errors naming ``name``."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            bound = ">= 0" if allow_zero else "> 0"
            raise argparse.ArgumentTypeError(f"{name} must be finite and {bound}, got {text!r}")
        return value

    parse.__name__ = name
    return parse


def boundary_speed(text: str) -> str | float:
    """An argparse type of ``--start``/``--end``: auto, original, rest, free or a speed >= 0."""
    if text in ("auto", "original", "rest", "free"):
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be auto, original, rest, free or a path speed >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"path speed must be finite and >= 0, got {text!r}")
    return value


def _grid(text: str) -> str | int:
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer or auto, got {text!r}") from None


def register(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``retime`` sub-command to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "retime", help="fastest timing of a trajectory's path within the stability constraints")
    parser.add_argument("run_file", metavar="RUN.npz", help="planned trajectory file")
    parser.add_argument("--out", required=True, metavar="RETIMED.npz",
                        help="where to write the re-timed trajectory")
    parser.add_argument("--margin-normal", type=positive_float("--margin-normal", True),
                        default=0.0, metavar="N_MIN",
                        help="require N_i >= N_MIN [N] (default: 0)")
    parser.add_argument("--friction-scale", type=positive_float("--friction-scale"),
                        default=1.0, metavar="K",
                        help="use K * rho as the friction coefficient, 0 < K <= 1 (default: 1)")
    parser.add_argument("--max-speed", type=positive_float("--max-speed"), default=None,
                        help="limit on |v| [m/s] (default: none)")
    parser.add_argument("--max-heading-rate", type=positive_float("--max-heading-rate"),
                        default=None, help="limit on |heading rate| [rad/s] (default: none)")
    parser.add_argument("--max-vdot", type=positive_float("--max-vdot"), default=None,
                        help="limit on |vdot| [m/s^2] (default: none)")
    parser.add_argument("--grid", type=_grid, default="auto", metavar="N",
                        help="grid points along the path, or auto: 4 per planned step, at "
                        "least 100 (default: %(default)s)")
    parser.add_argument("--parameter", choices=("arclength", "time"), default="arclength",
                        help="path parameter s (default: %(default)s)")
    parser.add_argument("--start", type=boundary_speed, default="auto",
                        help="start: auto (planned speed if feasible, else the nearest feasible "
                        "one) | original (planned, error if infeasible) | rest | free | a path "
                        "speed (default: auto)")
    parser.add_argument("--end", type=boundary_speed, default="auto",
                        help="end: auto (planned speed if feasible, else the nearest feasible "
                        "one) | original (planned, error if infeasible) | rest | free | a path "
                        "speed (default: auto)")
    parser.add_argument("--check", choices=("toppra",), default=None,
                        help="cross-check the optimum with TOPP-RA (durations within 1 %%)")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    parser.add_argument("--figure", default=None, metavar="PNG",
                        help="save sd(s) against its limits and the constraint margins")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=_cmd_retime)
    return parser


def _cmd_retime(args: argparse.Namespace) -> int:
    from mm_fac import timescaling
    from mm_fac.errors import TrajectoryFileError
    from mm_fac.trajectory import Trajectory

    out = pathlib.Path(args.out)
    if out.suffix != ".npz":
        raise InputError(f"--out must end in .npz, got {args.out!r}")
    if out.exists() and not args.overwrite:
        raise TrajectoryFileError(f"{out} exists; pass --overwrite to replace it")
    if args.grid != "auto" and args.grid < 3:
        raise InputError(f"--grid must be >= 3, got {args.grid}")
    if args.friction_scale > 1:
        raise InputError(f"--friction-scale must be <= 1, got {args.friction_scale}")
    planned = Trajectory.load(args.run_file)
    limits = timescaling.Limits(
        margin_normal=args.margin_normal, friction_scale=args.friction_scale,
        max_speed=args.max_speed, max_heading_rate=args.max_heading_rate,
        max_vdot=args.max_vdot)
    result = timescaling.retime(
        planned, n_grid=args.grid, parameter=args.parameter, limits=limits, start=args.start,
        end=args.end, check=args.check, failure_dir=out.parent, source=str(args.run_file))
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
    print(f"path       {planned.path_length:.3f} m, {result.problem.n_points} grid points "
          f"({args.parameter})")
    print(f"duration   {result.original_duration:.4f} s planned -> "
          f"{result.solution.duration:.4f} s re-timed "
          f"({result.solution.status}, {result.solution.stats.get('iterations')} IPOPT "
          f"iterations, {result.solution.solve_seconds:.3f} s)")
    if result.toppra is not None:
        print(f"TOPP-RA    {result.toppra.duration:.4f} s "
              f"(ratio {payload['toppra_ratio']:.6f})")
    print(f"tightest   {tight['name']}: binds at {tight['count']} of "
          f"{result.problem.n_points} grid points, s in [{tight['s_first']:.3f}, "
          f"{tight['s_last']:.3f}] {unit}")
    for note in result.notes:
        print(f"note       {note}")
    print(f"written    {out}" + (f"; figure {figure}" if figure else ""))
    return 0
