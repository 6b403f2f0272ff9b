"""Sweeps and studies: planners on the same seeded start/goal pairs, one table.

``mm-fac sweep [STUDY.toml] [--pairs 30] [--seed 0] [--scenario paper_base_1] [--terrain SPEC]...
[--planners search,greedy,ompl-rrt] [--metrics fac] [--arm none]... [--contact-model lateral,cwc]
[--time-limit 10] [--max-expansions N] [--out DIR] [--workers N | --address ADDR] [--json]``,
the same as ``python -m planners.cli.study``. A study (:mod:`planners.studies.definition`: a TOML file or these
options) expands to jobs, one plan each: terrains x seeded random start/goal pairs (at least
``min_distance`` apart, random start heading, at rest, in the scenario's workspace) x robot
variants ``arm`` (``none``: the base alone; ``free``; ``locked:PHI1_DEG,PHI2_DEG``; ``locked``:
the scenario's ``[locked]`` configurations) x contact models x planners
(:data:`planners.algorithms.config.PLANNER_NAMES`) x node metrics. The default planners are ``search``,
``greedy`` and, when the ``[ompl]`` extra is installed, ``ompl-rrt``. Jobs run in this process
(``--workers 1``) or as Ray tasks (:mod:`planners.studies.runner`; by default on every CPU when Ray
is installed); with ``--out DIR`` every job is
written as it finishes and a rerun resumes (:mod:`planners.studies.results`), with the figures of
:mod:`planners.study_figures`.

The table has one row per label (the planner, and the metric, model and arm when they vary):
reached pairs, mean path length and duration of the reached runs, the mean of the least
normalised FAC of a run over the pairs every row reached, planning time (median, max; and the
search's time to its first path), statuses. Below it, for every other row against the first,
the mean least FAC on the pairs both reached, and why each row missed the pairs it missed
(:func:`why_missed`: the start, the goal region, or the planner). ``--json`` prints one object:
``rows`` (one per job) and ``summary`` (the table's rows). Bad input is a one-line error,
exit 2; Ctrl-C exits 130 after writing what finished.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac.errors import InputError
from mm_fac.physics.contact import CONTACT_MODELS, INVERSES
from planners.algorithms.config import PLANNER_NAMES
from planners.algorithms.metrics import METRICS
from planners.cli.options import Parser, finite_float, run_command
from planners.experiments.scenario import Scenario
from planners.studies.runner import format_study


def sweep(scenario: Scenario, n_pairs: int = 30, seed: int = 0,
          planners: Sequence[str] | None = None, metrics: Sequence[str] = ("fac",),
          arm: str = "none", time_limit: float | None = None, quiet: bool = True,
          contact_model: str | None = None, inverse: str | None = None) -> dict[str, Any]:
    """Plan every pair with every planner and metric in this process; the table and the runs.

    A study (:mod:`planners.studies.definition`) of one terrain, model and arm, run by
    :func:`planners.studies.runner.run_study` without a results folder. Returns ``{"rows": [...],
    "comparisons": [...], "runs": [...], "scenario", "terrain", "pairs", "seed", "arm",
    "planners", "metrics", "time_limit", "seconds"}``: ``rows`` from :func:`table`,
    ``comparisons`` from :func:`compare_to_first`, ``runs`` the study's rows
    (:data:`planners.studies.results.ROW_COLUMNS`) plus ``start`` and ``goal`` lists.
    ``contact_model`` (``paper``, ``lateral``, ``cwc``) and ``inverse`` (``truncated``,
    ``smooth``) replace the scenario's.
    """
    from planners.studies.definition import study_from_dict
    from planners.studies.runner import run_study

    if isinstance(n_pairs, bool) or not isinstance(n_pairs, int | np.integer) or n_pairs < 1:
        raise InputError(f"the sweep needs at least one start/goal pair, got {n_pairs!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"the sweep's seed must be an integer >= 0, got {seed!r}")
    data: dict[str, Any] = {"name": scenario.name, "scenario": scenario,
                            "pairs": {"count": int(n_pairs), "seed": int(seed)},
                            "metrics": list(metrics), "arms": [arm]}
    if planners is not None:
        data["planners"] = list(planners)
    if time_limit is not None:
        data["time_limit"] = time_limit
    if contact_model is not None:
        data["contact_models"] = [contact_model]
    if inverse is not None:
        data["planner"] = {"inverse": inverse}
    study = study_from_dict(data)
    result = run_study(study, quiet=quiet)
    settings = study.scenario_settings()
    runs = [dict(r, start=[r["start_x"], r["start_y"], r["start_heading"]],
                 goal=[r["goal_x"], r["goal_y"]]) for r in result.rows]
    return {"rows": result.summary, "comparisons": result.comparisons,
            "runs": runs, "scenario": scenario.name, "terrain": scenario.terrain_spec,
            "pairs": int(n_pairs), "seed": int(seed), "arm": arm,
            "planners": list(study.planners), "metrics": list(study.metrics),
            "time_limit": settings.planner.time_limit,
            "contact_model": study.contact_models[0], "inverse": settings.planner.contact.inverse,
            "seconds": result.seconds}


def _int_at_least(name: str, minimum: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {value}")
        return value

    parse.__name__ = name
    return parse


def _names(name: str) -> Any:
    def parse(text: str) -> list[str]:
        values = [v.strip() for v in text.split(",") if v.strip()]
        if not values:
            raise argparse.ArgumentTypeError(f"{name} needs at least one name")
        return values

    parse.__name__ = name
    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``mm-fac sweep`` and ``python -m planners.cli.study`` (the same)."""
    parser.add_argument("study", nargs="?", default=None,
                        help="study file (.toml, see planners.studies.definition) or a shipped study "
                             "(locked_arms, planners_and_models); the options below replace "
                             "its keys")
    parser.add_argument("--pairs", type=_int_at_least("--pairs", 1), default=None,
                        help="random start/goal pairs (default: the file's, else 30)")
    parser.add_argument("--seed", type=_int_at_least("--seed", 0), default=None,
                        help="seed of the pairs (default: the file's, else 0)")
    parser.add_argument("--scenario", default=None,
                        help="robot and planner settings: a shipped name or a .toml file "
                             "(default: the file's, else paper_base_1)")
    parser.add_argument("--terrain", action="append", default=None,
                        help="terrain spec, repeat for several (default: the scenario's)")
    parser.add_argument("--planners", type=_names("--planners"), default=None,
                        help=f"comma-separated, of {', '.join(PLANNER_NAMES)} (default: "
                             "search,greedy and ompl-rrt if installed)")
    parser.add_argument("--metrics", type=_names("--metrics"), default=None,
                        help=f"comma-separated node metrics, of {', '.join(METRICS)} "
                             "(default: fac)")
    parser.add_argument("--arm", action="append", default=None,
                        help="none | free | locked:DEG,DEG | locked:NAME | locked (every "
                             "[locked] configuration of the scenario); repeat for several "
                             "(default: none)")
    parser.add_argument("--contact-model", type=_names("--contact-model"), action="extend",
                        default=None, help=f"comma-separated, of {', '.join(CONTACT_MODELS)} "
                                           "(default: the scenario's)")
    parser.add_argument("--inverse", choices=INVERSES, default=None,
                        help="how A is inverted (default: the scenario's)")
    parser.add_argument("--time-limit", type=finite_float("--time-limit"), default=None,
                        help="per plan, search and OMPL [s] (default: the scenario's, 10)")
    parser.add_argument("--max-expansions", type=_int_at_least("--max-expansions", 0),
                        default=None,
                        help="per plan: the search's expansions, OMPL's propagations; a plan "
                             "it bounds repeats exactly (default: none, the time limit)")
    parser.add_argument("--out", default=None,
                        help="results folder: each job's row and trajectory as it finishes, "
                             "rows.csv, summary, figures; rerun to resume (default: nothing "
                             "kept)")
    parser.add_argument("--resume", action=argparse.BooleanOptionalAction, default=True,
                        help="skip the jobs --out already holds (default: on)")
    parser.add_argument("--workers", type=_int_at_least("--workers", 1), default=None,
                        help="jobs at once: 1 in this process, N > 1 on a local Ray instance "
                             "(pip install '.[ray]') (default: every CPU with Ray installed, "
                             "else 1)")
    parser.add_argument("--address", default=None,
                        help="join this Ray cluster (HOST:PORT, or auto) instead")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object: rows (one per job) and summary")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def study_data(args: argparse.Namespace) -> tuple[dict[str, Any], str, pathlib.Path | None]:
    """The study's keys from its file (if any) with the options' replacements.

    Returns (keys, source file or "", the file's folder or None).
    """
    from planners.studies.definition import read_study_file

    data: dict[str, Any] = {}
    source, base = "", None
    if args.study is not None:
        data, source, base = read_study_file(args.study)
    if args.pairs is not None or args.seed is not None:
        draw = dict(data.get("pairs", {})) if isinstance(data.get("pairs"), dict) else {}
        data.pop("pair", None)
        if args.pairs is not None:
            draw["count"] = args.pairs
        if args.seed is not None:
            draw["seed"] = args.seed
        data["pairs"] = draw
    for option, key in (("scenario", "scenario"), ("terrain", "terrains"),
                        ("planners", "planners"), ("metrics", "metrics"), ("arm", "arms"),
                        ("contact_model", "contact_models"), ("time_limit", "time_limit"),
                        ("max_expansions", "max_expansions")):
        value = getattr(args, option)
        if value is not None:
            data[key] = value
            if key == "scenario":
                base = None  # a path on the command line is the working folder's
    if args.inverse is not None:
        data["planner"] = dict(data.get("planner", {}), inverse=args.inverse)
    return data, source, base


def run_args(args: argparse.Namespace) -> int:
    """Run the study the parsed options describe; print it; the exit code (130: Ctrl-C)."""
    from planners.cli.options import EXIT_INTERRUPTED, print_json
    from planners.studies.definition import study_from_dict
    from planners.studies.runner import run_study

    data, source, base = study_data(args)
    study = study_from_dict(data, source, base)
    if args.out is None and not args.json:
        print("note: results are not kept; give --out DIR to keep every job as it finishes "
              "and to resume", file=sys.stderr)
    from planners.studies.runner import default_workers

    workers = default_workers() if args.workers is None else args.workers
    result = run_study(study, args.out, workers, args.address, args.resume, args.quiet,
                       figures=not args.no_figures)
    if result.interrupted:
        print(f"interrupted: {len(result.rows)} of {result.jobs} jobs finished"
              + (f" and kept in {args.out}; rerun the same command to plan the rest"
                 if args.out else ""), file=sys.stderr)
    if args.json:
        print_json(result.as_dict())
    else:
        print(format_study(result))
        if args.out is not None:
            print(f"wrote {len(result.rows)} jobs, rows.csv, summary.txt and "
                  f"{sum(f.suffix == '.png' for f in result.files)} figures into {args.out}")
    return EXIT_INTERRUPTED if result.interrupted else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry; returns the exit code (2 for bad input, 130 for Ctrl-C)."""
    parser = Parser(prog="python -m planners.cli.study", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    return run_command(parser.prog, lambda: run_args(args))


if __name__ == "__main__":
    raise SystemExit(main())
