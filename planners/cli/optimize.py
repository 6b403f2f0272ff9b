"""``mm-fac optimize``: path, arm motion and timing optimised together under the cwc condition.

Writes ``--out OPT.npz`` (an existing file is refused without ``--overwrite``). ``--json``
prints one object with the keys ``duration_before``, ``duration_retimed``, ``duration_after``,
``status``, ``solver_status``, ``verified``, ``solve_seconds``, ``build_seconds``,
``iterations``, ``n_variables``, ``n_constraints``, ``n_intervals``, ``min_margin``,
``min_slack``, ``min_normal``, ``max_defect``, ``samples_checked``, ``samples_failed``,
``path_length``, ``objective``, ``notes`` and ``out`` (``null`` when nothing was written).

The optimum is written to ``--out`` only when IPOPT converged and the independent check passed
(status ``solved``); otherwise the command says why and exits with code 1.
"""

from __future__ import annotations

import argparse
from typing import Any

from mm_fac.errors import InputError
from planners.cli.options import (
    add_json,
    add_out,
    add_path_limits,
    check_out_file,
    end_speed,
    int_at_least,
    int_or_auto,
    positive_float,
    print_json,
)

EXIT_NOT_SOLVED = 1
"""Exit code when IPOPT did not converge or the optimum failed the independent check."""


def register(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``optimize`` sub-command to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "optimize", help="optimise a trajectory's path, arm motion and timing together "
        "(direct collocation, cwc condition)")
    parser.add_argument("run_file", metavar="RUN.npz", help="planned trajectory file")
    add_out(parser, "the optimised trajectory file (.npz), written only if it passes the "
                    "check", "OPT.npz")
    parser.add_argument("--objective", choices=("time", "stability", "mixed"), default="time",
                        help="time: shortest duration; stability: largest smallest normalised "
                        "slack of the friction pyramids; mixed: T / T_retimed - W * slack "
                        "(default: %(default)s)")
    parser.add_argument("--stability-weight", type=positive_float("--stability-weight", True),
                        default=1.0, metavar="W", help="W of --objective mixed (default: 1)")
    for end in ("start", "end"):
        parser.add_argument(f"--{end}-speed", type=end_speed(f"--{end}-speed"), default="auto",
                            metavar="auto|original|rest|free|M/S",
                            help=f"speeds at the {end}: auto (the re-timing's) | original "
                                 "(planned) | rest | free | a base speed v [m/s] (default: "
                                 "auto)")
    add_path_limits(parser)
    parser.add_argument("--intervals", type=int_or_auto("--intervals", 2), default="auto",
                        metavar="N|auto",
                        help="collocation intervals, or auto: one per 0.25 s of the re-timed "
                        "duration, 20 to 60 (default: %(default)s)")
    parser.add_argument("--max-iter", type=int_at_least("--max-iter", 1), default=1000,
                        help="IPOPT's iteration limit (default: %(default)s)")
    add_json(parser)
    parser.set_defaults(run=_cmd_optimize)
    return parser


def _cmd_optimize(args: argparse.Namespace) -> int:
    from mm_fac.optimize import check_min_normal, optimize_trajectory
    from mm_fac.timescaling import Limits
    from mm_fac.trajectory import Trajectory

    out = check_out_file(args.out, args.overwrite, (".npz",))
    planned = Trajectory.load(args.run_file)
    robot = planned.info.load_robot()
    try:
        check_min_normal(robot, args.min_normal)
    except InputError as error:
        raise InputError("--min-normal: " + str(error)) from None
    limits = Limits(min_normal=args.min_normal, friction_scale=args.friction_scale,
                    max_speed=args.max_speed)
    result = optimize_trajectory(
        planned, robot, objective=args.objective, start=args.start_speed, end=args.end_speed,
        limits=limits, n_intervals=args.intervals, stability_weight=args.stability_weight,
        max_iter=args.max_iter, source=str(args.run_file))
    written = None
    if result.status == "solved":
        written = str(result.trajectory.save(out, overwrite=args.overwrite))
    payload: dict[str, Any] = {**result.summary(), "out": written}
    if args.json:
        print_json(payload)
        return 0 if written else EXIT_NOT_SOLVED
    _print(result, planned, written)
    return 0 if written else EXIT_NOT_SOLVED


def _print(result: Any, planned: Any, written: str | None) -> None:
    check = result.verification
    retimed = ("n/a (re-timing failed)" if result.retimed is None
               else f"{result.duration_retimed:.4f} s")
    print(f"path       {planned.path_length:.3f} m planned -> "
          f"{result.trajectory.path_length:.3f} m optimised")
    print(f"duration   {result.duration_before:.4f} s planned -> {retimed} re-timed -> "
          f"{result.duration_after:.4f} s optimised ({result.objective})")
    print(f"IPOPT      {result.solver_status}, {result.iterations} iterations, "
          f"{result.solve_seconds:.2f} s (setup {result.build_seconds:.2f} s); "
          f"{result.n_variables} variables, {result.n_constraints} constraints, "
          f"{result.n_intervals} intervals")
    print(f"check      {'passed' if check.passed else 'FAILED'}: {check.n_samples} resampled "
          f"states (cwc), worst facet margin {check.min_margin:.4g} N at t = "
          f"{check.worst_time:.3f} s, {check.n_failed} failing; least N {check.min_normal:.4g} "
          f"N; max defect {check.max_defect:.2g} m")
    for note in result.notes:
        print(f"note       {note}")
    if written:
        print(f"written    {written}")
    else:
        print(f"not written: status {result.status}")
