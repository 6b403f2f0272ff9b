"""``mm-fac compare`` and ``mm-fac compare-locked``: several plans of a scenario, one folder.

``compare`` runs the paper's comparisons (the free arm from each arm start, the base alone,
the other metrics; Figs. 13-16, Table 3), ``compare-locked`` each of the scenario's
``[locked]`` configurations against the free arm. Both write figures, ``summary.md``/``.csv``,
``extras.json`` and the trajectories into ``--out DIR``; an existing folder holding anything
is refused without ``--overwrite``. ``--json`` prints one object: ``rows``, ``files``,
``extras``.
"""

from __future__ import annotations

import argparse
import pathlib
from typing import Any

from mm_fac.errors import InputError
from planners.cli.options import (
    add_arm,
    add_contact,
    add_json,
    add_out,
    add_plan_problem,
    add_planner,
    add_quiet,
    check_out_folder,
    print_json,
    scenario_from_args,
)


def _add_common(parser: argparse.ArgumentParser) -> None:
    add_plan_problem(parser)
    add_contact(parser)
    add_planner(parser)
    add_out(parser, "the output folder", "DIR", overwrite="replace what --out holds")
    add_quiet(parser)
    add_json(parser)


def register(commands: Any) -> None:
    """Add ``compare`` and ``compare-locked`` to ``commands`` (argparse sub-parsers)."""
    parser = commands.add_parser("compare", help="the paper's comparisons, figures")
    _add_common(parser)
    parser.add_argument("--optimize", action="store_true",
                        help="add the first run re-timed and optimised (mm-fac optimize, rest "
                             "to rest) to the figures, the table and a 3D page, "
                             "optimized_view.html")
    parser.set_defaults(run=run_compare)
    locked = commands.add_parser("compare-locked",
                                 help="locked arm configurations against the free arm")
    _add_common(locked)
    add_arm(locked, repeatable=True, default=None,
            what="the locked arms compared with the free one: locked:NAME or locked:DEG,DEG,..."
                 " [deg]; repeat for several (default: every [locked] configuration of the "
                 "scenario)")
    locked.set_defaults(run=run_compare_locked)


def print_rows(rows: list[dict[str, Any]], files: list[pathlib.Path], as_json: bool,
               extras: dict[str, Any]) -> None:
    """The comparison table (or one JSON object: ``rows``, ``files``, ``extras``)."""
    if as_json:
        print_json({"rows": rows, "files": [str(f) for f in files], "extras": extras})
        return
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows if "scenario" in r))
    if len(scenarios) > 1:  # the demo: the runs of several scenarios
        rows = [dict(r, label=f"{r['scenario']}: {r['label']}") for r in rows]
    width = max([18, *(len(r["label"]) + 2 for r in rows)])
    print(f"{'run':<{width}}{'status':<21}{'steps':>6}{'length':>9}{'minFAC':>8}{'meanFAC':>8}"
          f"{'minTip':>8}{'minSSM':>8}{'minNESM':>8}{'minN':>8}{'plan s':>8}")
    for r in rows:
        print(f"{r['label']:<{width}}{r['status']:<21}{r['steps']:>6}{r['path_length']:>9.2f}"
              f"{r['min_normalized_fac']:>8.3f}{r['mean_normalized_fac']:>8.3f}"
              f"{r['min_normalized_tipover']:>8.3f}{r['min_ssm']:>8.3f}{r['min_nesm']:>8.3f}"
              f"{r['min_N']:>8.2f}"
              f"{r['planning_seconds']:>8.1f}")
    print(f"wrote {len(files)} files into {files[0].parent if files else '-'}")


def run_compare(args: argparse.Namespace) -> int:
    """Run :func:`planners.compare` into ``--out``; the exit code."""
    import planners

    scenario = scenario_from_args(args)
    check_out_folder(args.out, args.overwrite)
    result = planners.compare(scenario, args.out, quiet=args.quiet, overwrite=args.overwrite,
                              optimize=args.optimize)
    print_rows(result.rows, result.files, args.json, result.extras)
    return 0


def _with_locked(scenario: Any, arms: list[str]) -> Any:
    """The scenario whose ``[locked]`` configurations are the ``--arm`` ones, in their order."""
    from dataclasses import replace

    from planners.experiments.runs import parse_arm

    chosen: dict[str, tuple[float, ...]] = {}
    for arm in arms:
        if not arm.startswith("locked:"):
            raise InputError(f"--arm {arm}: compare-locked compares locked arms with the free "
                             "one; give locked:NAME or locked:DEG,DEG,...")
        _, angles = parse_arm(arm, scenario.locked_configurations)
        name = arm[len("locked:"):]
        if name in chosen:
            raise InputError(f"--arm {arm} is given twice")
        chosen[name] = tuple(angles or ())
    return replace(scenario, locked_configurations=chosen)


def run_compare_locked(args: argparse.Namespace) -> int:
    """Run :func:`planners.compare_locked` into ``--out``; the exit code."""
    import planners

    scenario = scenario_from_args(args)
    if args.arm is not None:
        scenario = _with_locked(scenario, args.arm)
    if not scenario.with_arm or not scenario.locked_configurations:
        raise InputError(f"scenario {scenario.name!r} has no arm or no [locked] configurations")
    check_out_folder(args.out, args.overwrite)
    result = planners.compare_locked(scenario, args.out, quiet=args.quiet,
                                     overwrite=args.overwrite)
    print_rows(result.rows, result.files, args.json, result.extras)
    return 0
