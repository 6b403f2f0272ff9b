"""``mm-fac study``: many plans (terrains x pairs x arms x contact models x planners x metrics).

``mm-fac study [STUDY.toml | NAME] [--pairs N] [--pairs-seed S] [--scenario NAME|FILE]
[--terrain SPEC]... [--robot NAME|PATH] [--arm MODE]... [--contact-model M]... [--planner P]...
[--metric M]... [--time-limit S] [--max-expansions E] [--out DIR [--overwrite]] [--workers N |
--address ADDR] [--json]``. A study (:mod:`planners.studies.definition`: a TOML file, a shipped
one by name, or these options, which replace the file's keys) expands to jobs, one plan each,
run by :func:`planners.run_study` in this process (``--workers 1``) or as Ray tasks. With
``--out DIR`` every job is written as it finishes; rerunning the same command on the same
folder resumes it (the folder of another study is refused), ``--overwrite`` plans every job
again. ``--json`` prints one object (:meth:`planners.StudyResult.as_dict`): ``rows`` (one per
job), ``summary``, ``comparisons``, ``jobs``, ``finished``, ``resumed``, ``failed``,
``interrupted``, ``seconds``. Ctrl-C exits 130 after writing what finished.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from typing import Any

from mm_fac.errors import InputError
from planners.cli.options import (
    EXIT_INTERRUPTED,
    PLANNER_SETTINGS,
    add_arm,
    add_contact,
    add_json,
    add_planner,
    add_quiet,
    add_robot,
    add_scenario,
    add_terrain,
    int_at_least,
    print_json,
    with_robot,
)


def register(commands: Any) -> None:
    """Add ``study`` to ``commands`` (an argparse sub-parsers object)."""
    from planners.algorithms.config import PLANNER_NAMES
    from planners.algorithms.metrics import METRICS

    parser = commands.add_parser(
        "study", help="a study: many plans (terrains x pairs x arms x models x planners), "
                      "resumable, in process or on Ray",
        description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("study", nargs="?", default=None, metavar="STUDY.toml|NAME",
                        help="study file (.toml, see planners.studies.definition) or a shipped "
                             "study (locked_arms, planners_and_models); the options replace "
                             "its keys")
    parser.add_argument("--pairs", type=int_at_least("--pairs", 1), default=None,
                        help="random start/goal pairs (default: the file's, else 30)")
    parser.add_argument("--pairs-seed", type=int_at_least("--pairs-seed", 0), default=None,
                        help="seed of the pairs' draw (default: the file's, else 0)")
    add_scenario(parser)
    add_terrain(parser, repeatable=True)
    add_robot(parser)
    add_arm(parser, repeatable=True, default=None)
    add_contact(parser, repeatable=True)
    parser.add_argument("--planner", choices=PLANNER_NAMES, action="append", default=None,
                        help="algorithm; repeat for several (default: search, greedy and "
                             "ompl-rrt if installed)")
    parser.add_argument("--metric", choices=sorted(METRICS), action="append", default=None,
                        help="node metric; repeat for several (default: fac)")
    add_planner(parser, algorithm=False)
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="results folder: each job's row and trajectory as it finishes, "
                             "rows.csv, summary, figures; the same study there resumes "
                             "(default: nothing kept)")
    parser.add_argument("--overwrite", action="store_true",
                        help="plan every job again instead of resuming --out")
    parser.add_argument("--workers", type=int_at_least("--workers", 1), default=None,
                        help="jobs at once: 1 in this process, N > 1 on a local Ray instance "
                             "(pip install '.[ray]') (default: every CPU with Ray installed, "
                             "else 1)")
    parser.add_argument("--address", default=None, metavar="HOST:PORT",
                        help="join this Ray cluster (HOST:PORT, or auto) instead")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    add_quiet(parser)
    add_json(parser)
    parser.set_defaults(run=run)


def study_data(args: argparse.Namespace) -> tuple[dict[str, Any], str, pathlib.Path | None]:
    """The study's keys from its file (if any) with the options' replacements.

    Returns (keys, source file or "", the file's folder or None).
    """
    import planners
    from planners.studies.definition import read_study_file

    data: dict[str, Any] = {}
    source, base = "", None
    if args.study is not None:
        data, source, base = read_study_file(args.study)
    if args.pairs is not None or args.pairs_seed is not None:
        draw = dict(data.get("pairs", {})) if isinstance(data.get("pairs"), dict) else {}
        data.pop("pair", None)
        if args.pairs is not None:
            draw["count"] = args.pairs
        if args.pairs_seed is not None:
            draw["seed"] = args.pairs_seed
        data["pairs"] = draw
    for option, key in (("scenario", "scenario"), ("terrain", "terrains"),
                        ("planner", "planners"), ("metric", "metrics"), ("arm", "arms"),
                        ("contact_model", "contact_models"), ("time_limit", "time_limit"),
                        ("max_expansions", "max_expansions")):
        value = getattr(args, option)
        if value is not None:
            data[key] = value
            if key == "scenario":
                base = None  # a path on the command line is the working folder's
    settings = {key: getattr(args, key) for key in ("inverse", "rho", "rcond", *PLANNER_SETTINGS)
                if key not in ("time_limit", "max_expansions") and getattr(args, key) is not None}
    if settings:
        data["planner"] = dict(data.get("planner", {}), **settings)
    if args.robot is not None:
        name = str(data.get("scenario", "paper_base_1"))
        if base is not None and pathlib.Path(name).suffix and not pathlib.Path(name).is_absolute():
            name = str((base / name).resolve())
        data["scenario"] = with_robot(planners.load_scenario(name), args.robot)
    return data, source, base


def run(args: argparse.Namespace) -> int:
    """Run the study the options describe; print it; the exit code (130: Ctrl-C)."""
    import planners
    from planners.studies.runner import default_workers

    if args.overwrite and args.out is None:
        raise InputError("--overwrite replaces what --out holds; give --out DIR")
    data, source, base = study_data(args)
    study = planners.study_from_dict(data, source, base)
    if args.out is None and not args.json:
        print("note: results are not kept; give --out DIR to keep every job as it finishes "
              "and to resume", file=sys.stderr)
    workers = default_workers() if args.workers is None else args.workers
    result = planners.run_study(study, args.out, workers, args.address,
                                resume=not args.overwrite, quiet=args.quiet,
                                figures=not args.no_figures)
    if result.interrupted:
        print(f"interrupted: {len(result.rows)} of {result.jobs} jobs finished"
              + (f" and kept in {args.out}; rerun the same command to plan the rest"
                 if args.out else ""), file=sys.stderr)
    if args.json:
        print_json(result.as_dict())
    else:
        print(planners.format_study(result))
        if args.out is not None:
            print(f"wrote {len(result.rows)} jobs, rows.csv, summary.txt and "
                  f"{sum(f.suffix == '.png' for f in result.files)} figures into {args.out}")
    return EXIT_INTERRUPTED if result.interrupted else 0
