"""The ``mm-fac`` console script: mm_fac's commands plus the planners' commands.

``plan | compare | compare-locked | demo`` are thin layers over :mod:`planners`; imports go
one way, planners -> mm_fac. What can be refused without planning is refused first: a free
arm whose FAC grid is beyond the counter's budget (checked from the URDF's joints, before the
robot and its meshes are loaded; the error says how to hold the arm or drop it) and output
files that exist (without ``--overwrite``).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

from mm_fac.errors import InputError
from mm_fac.physics.contact import CONTACT_MODELS, INVERSES
from mm_fac.trajectory import Trajectory
from planners.algorithms.config import PLANNER_NAMES
from planners.algorithms.metrics import METRICS
from planners.cli import state_commands as mm_fac_cli
from planners.cli.options import EXIT_INTERRUPTED, finite_float, joint_list, print_json
from planners.experiments.comparison import compare, compare_locked
from planners.experiments.demo import DEMO_DIR, DEMO_SCENARIO, run_demo
from planners.experiments.runs import parse_arm, run_plan, summary
from planners.experiments.scenario import Scenario, list_scenarios, load_scenario


def _pair(name: str, count: int) -> Any:
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {count} comma-separated numbers, "
                                             f"got {text!r}") from None
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{name} must be {count} comma-separated finite "
                                             f"numbers, got {text!r}")
        return values

    parse.__name__ = name
    return parse


def _scenario_from_args(args: argparse.Namespace) -> Scenario:
    if args.scenario:
        scenario = load_scenario(args.scenario)
        if args.terrain or args.start or args.goal or getattr(args, "robot_arm", None):
            changes = {}
            if getattr(args, "robot_arm", None):
                changes["arm"] = None if args.robot_arm == "none" else args.robot_arm
                if changes["arm"] != scenario.arm:  # the scenario's angles are another arm's
                    changes.update(arm_starts={}, locked_configurations={}, free_joints=None)
            if args.terrain:
                changes["terrain_spec"] = args.terrain
            if args.start:
                x, y, heading_deg = args.start
                changes["start"] = (x, y, math.radians(heading_deg))
            if args.goal:
                changes["goal"] = args.goal
            from dataclasses import replace

            scenario = replace(scenario, **changes)
    else:
        if not (args.terrain and args.start and args.goal):
            raise InputError("give --scenario NAME|FILE, or all of --terrain, --start, --goal "
                             f"(shipped scenarios: {', '.join(list_scenarios())})")
        x, y, heading_deg = args.start
        scenario = Scenario(name="command_line", description="", terrain_spec=args.terrain,
                            arm=getattr(args, "robot_arm", None) or "paper",
                            start=(x, y, math.radians(heading_deg)), goal=args.goal)
    if getattr(args, "free_joints", None) is not None:
        from dataclasses import replace as replaced

        scenario = replaced(scenario, free_joints=tuple(args.free_joints))
    changes: dict[str, Any] = {}
    for key in ("contact_model", "inverse", "rho", "rcond", "max_steps", "seed", "dt",
                "candidates",
                "planner", "time_limit", "min_fac", "first_solution", "max_expansions"):
        value = getattr(args, key, None)
        if value is not None:
            changes[key] = value
    return scenario.with_planner(**changes) if changes else scenario


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help=f"shipped name ({', '.join(list_scenarios())}) "
                                           "or a .toml file")
    parser.add_argument("--terrain", help="terrain spec (overrides the scenario's)")
    parser.add_argument("--start", type=_pair("--start", 3), help="X,Y,HEADING_DEG [m, m, deg]")
    parser.add_argument("--goal", type=_pair("--goal", 2), help="X,Y [m]")
    parser.add_argument("--free-joints", type=joint_list, default=None,
                        help="arm joints whose accelerations are controls, names or 1-based "
                             "numbers, comma-separated (default: the scenario's, all); the "
                             "others are held at the arm start's angles")
    parser.add_argument("--contact-model", choices=CONTACT_MODELS, default=None,
                        help="contact model: lateral, paper, cwc (default: the scenario's; "
                             "lateral without one)")
    parser.add_argument("--inverse", choices=INVERSES, default=None,
                        help="how A is inverted: truncated (the paper's) or smooth (a smooth "
                             "cut-off, continuous; default: the scenario's, truncated)")
    parser.add_argument("--rho", type=finite_float("--rho"), default=None,
                        help="friction coefficient (default: the scenario's, 0.7)")
    parser.add_argument("--rcond", type=finite_float("--rcond"), default=None,
                        help="pseudo-inverse cut-off relative to sigma_max (default: the "
                             "scenario's, 1e-2)")
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--dt", type=finite_float("--dt"), default=None, help="step [s]")
    parser.add_argument("--candidates", type=int, default=None,
                        help="candidate controls per step")
    _add_planner(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--overwrite", action="store_true", help="replace existing files")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _planner_name(text: str) -> str:
    """``--planner``: an algorithm of PLANNER_NAMES; a metric name is the old ``--metric``."""
    if text in PLANNER_NAMES or text in METRICS:
        return text
    raise argparse.ArgumentTypeError(f"--planner must be one of {', '.join(PLANNER_NAMES)}, "
                                     f"got {text!r}")


def _add_planner(parser: argparse.ArgumentParser) -> None:
    """The algorithm and the search's options (plan, compare, compare-locked, demo)."""
    parser.add_argument("--planner", type=_planner_name, default=None,
                        help=f"algorithm: {' | '.join(PLANNER_NAMES)} (default: the "
                             "scenario's, search; ompl-* need the [ompl] extra)")
    parser.add_argument("--time-limit", type=finite_float("--time-limit"), default=None,
                        help="wall-clock limit of search and OMPL [s] (default: 10)")
    parser.add_argument("--min-fac", type=finite_float("--min-fac"), default=None,
                        help="search: least normalised FAC of every state, in [0, 1] "
                             "(default: 0, FAC > 0 only)")
    parser.add_argument("--first-solution", action="store_const", const=True, default=None,
                        help="search: stop at the first path instead of improving it")
    parser.add_argument("--max-expansions", type=int, default=None,
                        help="search: node budget; OMPL: propagation budget (default: none; "
                             "a run bounded by it repeats exactly for a seed)")


def _legacy_metric(args: argparse.Namespace) -> None:
    """``--planner fac|distance|tipover`` (the metric's old option name) -> ``--metric``."""
    if getattr(args, "planner", None) in METRICS:
        if getattr(args, "metric", None) not in (None, args.planner):
            raise InputError(f"--planner {args.planner} is the old name of --metric; it "
                             f"contradicts --metric {args.metric}")
        print(f"note: --planner {args.planner} is read as --metric {args.planner} (node "
              f"metric); --planner now selects the algorithm ({', '.join(PLANNER_NAMES)})",
              file=sys.stderr)
        args.metric, args.planner = args.planner, None


def _cmd_plan(args: argparse.Namespace) -> int:
    _legacy_metric(args)
    scenario = _scenario_from_args(args)
    parse_arm(args.arm)  # a bad --arm fails before anything is checked or planned
    Trajectory.check_target(args.out, args.overwrite)  # before planning, not after
    trajectory = run_plan(scenario, args.metric, args.arm, args.arm_start, quiet=args.quiet)
    out = trajectory.save(args.out, overwrite=args.overwrite)
    row = summary(args.metric or scenario.planner.metric, trajectory)
    payload = {key: row[key] for key in ("status", "steps", "path_length", "duration",
                                         "min_normalized_fac", "mean_normalized_fac",
                                         "min_tipover_margin", "planning_seconds")}
    payload.update(fac_exact=trajectory.metadata.get("fac_exact", True))
    payload.update(out=str(out), message=trajectory.metadata.get("message"),
                   scenario=scenario.name, planner=row["planner"], metric=row["metric"],
                   variant=row["variant"])
    stopped = trajectory.metadata.get("stopped_by") == "interrupted"
    if stopped:
        print(f"interrupted: the best path so far is saved in {out}", file=sys.stderr)
    if args.json:
        print_json(payload)
        return EXIT_INTERRUPTED if stopped else 0
    print(f"{scenario.name}: {payload['planner']} planner, metric {payload['metric']}, "
          f"{payload['variant']} -> "
          f"{payload['status']} ({payload['message']})")
    print(f"  steps {payload['steps']}, path {payload['path_length']:.3f} m, duration "
          f"{payload['duration']:.2f} s, planning {payload['planning_seconds']:.2f} s")
    print(f"  normalised FAC min {payload['min_normalized_fac']:.4f}, mean "
          f"{payload['mean_normalized_fac']:.4f}; min tip-over margin "
          f"{payload['min_tipover_margin']:.4g} N rad")
    print(f"  saved {out}")
    return EXIT_INTERRUPTED if stopped else 0


def _print_rows(rows: list[dict[str, Any]], files: list[pathlib.Path], as_json: bool,
                extras: dict[str, Any]) -> None:
    if as_json:
        print_json({"rows": rows, "files": [str(f) for f in files], "extras": extras})
        return
    header = f"{'run':<18}{'status':<21}{'steps':>6}{'length':>9}{'minFAC':>8}{'meanFAC':>8}" \
             f"{'minTip':>8}{'minN':>8}{'plan s':>8}"
    print(header)
    for r in rows:
        print(f"{r['label']:<18}{r['status']:<21}{r['steps']:>6}{r['path_length']:>9.2f}"
              f"{r['min_normalized_fac']:>8.3f}{r['mean_normalized_fac']:>8.3f}"
              f"{r['min_normalized_tipover']:>8.3f}{r['min_N']:>8.2f}"
              f"{r['planning_seconds']:>8.1f}")
    print(f"wrote {len(files)} files into {files[0].parent if files else '-'}")


def _cmd_compare(args: argparse.Namespace) -> int:
    _legacy_metric(args)
    scenario = _scenario_from_args(args)
    result = compare(scenario, args.out, quiet=args.quiet, overwrite=args.overwrite,
                     optimize=args.optimize)
    _print_rows(result.rows, result.files, args.json, result.extras)
    return 0


def _cmd_compare_locked(args: argparse.Namespace) -> int:
    _legacy_metric(args)
    scenario = _scenario_from_args(args)
    if scenario.arm is None or not scenario.locked_configurations:
        raise InputError(f"scenario {scenario.name!r} has no arm or no [locked] configurations")
    result = compare_locked(scenario, args.out, quiet=args.quiet, overwrite=args.overwrite)
    _print_rows(result.rows, result.files, args.json, result.extras)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    _legacy_metric(args)
    scenario = load_scenario(DEMO_SCENARIO)
    changes = {key: getattr(args, key) for key in ("planner", "time_limit", "min_fac",
                                                   "first_solution", "max_expansions")
               if getattr(args, key) is not None}
    result, seconds = run_demo(args.out, quiet=args.quiet, overwrite=True, html=not args.no_html,
                               scenario=scenario.with_planner(**changes))
    if args.json:
        print_json({"rows": result.rows, "files": [str(f) for f in result.files],
                     "extras": result.extras, "seconds": seconds})
        return 0
    _print_rows(result.rows, result.files, False, result.extras)
    print(f"demo finished in {seconds:.1f} s; open {pathlib.Path(args.out) / 'view.html'} "
          "in a browser for the 3D view")
    return 0


def register(commands: Any) -> None:
    """Add ``plan``, ``compare``, ``compare-locked``, ``sweep`` and ``demo`` to ``mm-fac``."""
    plan_parser = commands.add_parser("plan", help="plan a trajectory for a scenario")
    _add_common(plan_parser)
    plan_parser.add_argument("--metric", choices=sorted(METRICS), default=None,
                             help="node metric: candidate controls and stability measure "
                                  "(default: the scenario's, fac)")
    plan_parser.add_argument("--arm", default="free",
                             help="free | none | locked:PHI1_DEG,PHI2_DEG (default: free)")
    plan_parser.add_argument("--robot-arm", default=None,
                             help="arm model: paper, none, z1, ... or a URDF (default: the "
                                  "scenario's, paper without a scenario)")
    plan_parser.add_argument("--arm-start", default=None,
                             help="named initial arm configuration of the scenario (X_m0, ...)")
    plan_parser.add_argument("--out", required=True, help="trajectory file (.npz)")
    plan_parser.set_defaults(run=_cmd_plan)

    compare_parser = commands.add_parser("compare", help="the paper's comparisons, figures")
    _add_common(compare_parser)
    compare_parser.add_argument("--out", required=True, help="output folder")
    compare_parser.add_argument("--optimize", action="store_true",
                                help="add the first run re-timed and optimised (mm-fac "
                                "optimize, rest to rest) to the figures, the table and a 3D "
                                "page, optimized_view.html")
    compare_parser.set_defaults(run=_cmd_compare)

    locked_parser = commands.add_parser("compare-locked",
                                        help="locked arm configurations against the free arm")
    _add_common(locked_parser)
    locked_parser.add_argument("--out", default="mm-fac-compare-locked", help="output folder")
    locked_parser.set_defaults(run=_cmd_compare_locked)

    from planners.cli import study as sweep

    sweep_parser = commands.add_parser(
        "sweep", help="a study: many plans (terrains x pairs x planners x models x arms), "
                      "resumable, in process or on Ray",
        description=sweep.__doc__.split("\n\n")[1] if sweep.__doc__ else None)
    sweep.add_arguments(sweep_parser)
    sweep_parser.set_defaults(run=sweep.run_args)

    demo_parser = commands.add_parser("demo", help="the mobile-manipulator scenario end to end")
    demo_parser.add_argument("--out", default=DEMO_DIR, help="output folder (default: "
                                                             "%(default)s)")
    _add_planner(demo_parser)
    demo_parser.add_argument("--quiet", action="store_true")
    demo_parser.add_argument("--no-html", action="store_true", help="skip the 3D page")
    demo_parser.add_argument("--json", action="store_true")
    demo_parser.set_defaults(run=_cmd_demo)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mm-fac`` console script: every command of mm_fac and planners."""
    return mm_fac_cli.main(argv, extensions=(register,))


if __name__ == "__main__":
    sys.exit(main())
