"""``mm-fac plan``: plan one trajectory of a scenario (or of a terrain, start and goal).

What can be refused without planning is refused first: a bad ``--arm``, an arm start or a
locked configuration the scenario does not have, and an existing ``--out`` (without
``--overwrite``). ``--json`` prints one object: ``status``, ``steps``, ``path_length`` [m],
``duration`` [s], ``min_normalized_fac``, ``mean_normalized_fac``, ``min_tipover_margin``
[N rad], ``min_ssm``, ``min_nesm`` [m], ``min_tipping_energy`` [J], ``planning_seconds`` [s],
``fac_exact``, ``out``, ``message``, ``scenario``, ``planner``, ``metric``, ``variant``.
Ctrl-C keeps the best path so far and exits 130.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from planners.cli.options import (
    EXIT_INTERRUPTED,
    add_arm,
    add_contact,
    add_json,
    add_out,
    add_plan_problem,
    add_planner,
    add_quiet,
    check_out_file,
    check_plan_arm,
    print_json,
    scenario_from_args,
)
from planners.experiments.runs import summary


def register(commands: Any) -> None:
    """Add ``plan`` to ``commands`` (an argparse sub-parsers object)."""
    from planners.algorithms.metrics import METRICS

    parser = commands.add_parser("plan", help="plan a trajectory for a scenario")
    add_plan_problem(parser)
    add_arm(parser)
    add_contact(parser)
    add_planner(parser)
    parser.add_argument("--metric", choices=sorted(METRICS), default=None,
                        help="node metric: candidate controls and stability measure "
                             "(default: the scenario's, fac)")
    add_out(parser, "the trajectory file (.npz)", "RUN.npz")
    add_quiet(parser)
    add_json(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Plan the trajectory the options describe, save it to ``--out``; the exit code."""
    import planners

    scenario = scenario_from_args(args)
    check_plan_arm(args, scenario)  # before anything is planned
    check_out_file(args.out, args.overwrite, (".npz",))
    trajectory = planners.run_plan(scenario, args.metric, args.arm, quiet=args.quiet)
    out = trajectory.save(args.out, overwrite=args.overwrite)
    row = summary(args.metric or scenario.planner.metric, trajectory)
    payload = {key: row[key] for key in ("status", "steps", "path_length", "duration",
                                         "min_normalized_fac", "mean_normalized_fac",
                                         "min_tipover_margin", "min_ssm", "min_nesm",
                                         "min_tipping_energy", "planning_seconds")}
    payload.update(fac_exact=trajectory.metadata.get("fac_exact", True), out=str(out),
                   message=trajectory.metadata.get("message"), scenario=scenario.name,
                   planner=row["planner"], metric=row["metric"], variant=row["variant"])
    stopped = trajectory.metadata.get("stopped_by") == "interrupted"
    if stopped:
        print(f"interrupted: the best path so far is saved in {out}", file=sys.stderr)
    code = EXIT_INTERRUPTED if stopped else 0
    if args.json:
        print_json(payload)
        return code
    print(f"{scenario.name}: {payload['planner']} planner, metric {payload['metric']}, "
          f"{payload['variant']} -> {payload['status']} ({payload['message']})")
    print(f"  steps {payload['steps']}, path {payload['path_length']:.3f} m, duration "
          f"{payload['duration']:.2f} s, planning {payload['planning_seconds']:.2f} s")
    print(f"  normalised FAC min {payload['min_normalized_fac']:.4f}, mean "
          f"{payload['mean_normalized_fac']:.4f}; min tip-over margin "
          f"{payload['min_tipover_margin']:.4g} N rad")
    print(f"  least margins: static {payload['min_ssm']:.4g} m, energy (NESM) "
          f"{payload['min_nesm']:.4g} m, tipping energy {payload['min_tipping_energy']:.4g} J")
    print(f"  saved {out}")
    return code
