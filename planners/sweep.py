"""Sweeps and studies: planners on the same seeded start/goal pairs, one table.

``mm-fac sweep [STUDY.toml] [--pairs 30] [--seed 0] [--scenario paper_base_1] [--terrain SPEC]...
[--planners search,greedy,ompl-rrt] [--metrics fac] [--arm none]... [--contact-model lateral,cwc]
[--time-limit 10] [--max-expansions N] [--out DIR] [--workers N | --address ADDR] [--json]``,
the same as ``python -m planners.sweep``. A study (:mod:`planners.study`: a TOML file or these
options) expands to jobs, one plan each: terrains x seeded random start/goal pairs (at least
``min_distance`` apart, random start heading, at rest, in the scenario's workspace) x robot
variants ``arm`` (``none``: the base alone; ``free``; ``locked:PHI1_DEG,PHI2_DEG``; ``locked``:
the scenario's ``[locked]`` configurations) x contact models x planners
(:data:`planners.config.PLANNER_NAMES`) x node metrics. The default planners are ``search``,
``greedy`` and, when the ``[ompl]`` extra is installed, ``ompl-rrt``. Jobs run in this process
(``--workers 1``) or as Ray tasks (:mod:`planners.study_run`); with ``--out DIR`` every job is
written as it finishes and a rerun resumes (:mod:`planners.study_results`), with the figures of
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
import importlib.util
import pathlib
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from mm_fac.cli_args import Parser, finite_float, run_command
from mm_fac.contact import CONTACT_MODELS, INVERSES, ContactModel
from mm_fac.errors import InputError
from mm_fac.robot import Robot
from mm_fac.stability import default_grid
from mm_fac.state import State
from mm_fac.terrain import Terrain
from planners.config import PLANNER_NAMES
from planners.expansion import stable_states
from planners.metrics import METRICS
from planners.scenario import Scenario

if TYPE_CHECKING:
    from planners.study_run import StudyResult

GOAL_HEADINGS = 24
"""Headings a goal is tried with at rest (:func:`goal_stability`)."""

DEFAULT_PLANNERS: tuple[str, ...] = ("search", "greedy", "ompl-rrt")
"""Planners of a sweep by default (``ompl-rrt`` only with the ``[ompl]`` extra)."""


def default_planners() -> tuple[str, ...]:
    """:data:`DEFAULT_PLANNERS` without ``ompl-rrt`` when OMPL is not installed."""
    have_ompl = importlib.util.find_spec("ompl") is not None
    return tuple(p for p in DEFAULT_PLANNERS if have_ompl or not p.startswith("ompl"))


def random_pairs(n: int, seed: int, half_width: float = 5.0, min_distance: float = 6.0
                 ) -> list[tuple[tuple[float, float, float], tuple[float, float]]]:
    """``n`` seeded (start (x, y, heading), goal (x, y)) pairs in ``[-w, w]^2``.

    The first ``n`` of a longer draw with the same seed are the same pairs.
    """
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < n:
        start, goal = rng.uniform(-half_width, half_width, 2), rng.uniform(-half_width,
                                                                          half_width, 2)
        if np.linalg.norm(goal - start) < min_distance:
            continue
        pairs.append(((float(start[0]), float(start[1]), float(rng.uniform(-np.pi, np.pi))),
                      (float(goal[0]), float(goal[1]))))
    return pairs


def goal_stability(robot: Robot, terrain: Terrain, goal: tuple[float, float],
                   contact: ContactModel, headings: int = GOAL_HEADINGS) -> float:
    """Share of ``headings`` evenly spaced headings with FAC > 0 at rest at ``goal``.

    The arm at home; 0 means the goal itself cannot be stood on.
    """
    states = [State(goal[0], goal[1], 2 * np.pi * k / headings, arm_angles=robot.arm_home)
              for k in range(headings)]
    return float(np.mean(stable_states(robot, terrain, states, contact, default_grid(robot))))


def why_missed(run: dict[str, Any]) -> str:
    """Why a run did not reach: the start, the goal region, or the planner.

    ``start unstable`` (also a run that never left a start with FAC 0); ``goal region
    unstable`` (no heading at rest at the goal has FAC > 0); ``planner`` (the goal can be
    stood on: the planner's limits).
    """
    if run["status"] == "start_unstable" or (run["steps"] == 0
                                             and run["min_normalized_fac"] == 0):
        return "start unstable"
    if run["goal_stable_share"] == 0:
        return "goal region unstable"
    return "planner"


def sweep(scenario: Scenario, n_pairs: int = 30, seed: int = 0,
          planners: Sequence[str] | None = None, metrics: Sequence[str] = ("fac",),
          arm: str = "none", time_limit: float | None = None, quiet: bool = True,
          contact_model: str | None = None, inverse: str | None = None) -> dict[str, Any]:
    """Plan every pair with every planner and metric in this process; the table and the runs.

    A study (:mod:`planners.study`) of one terrain, model and arm, run by
    :func:`planners.study_run.run_study` without a results folder. Returns ``{"rows": [...],
    "comparisons": [...], "runs": [...], "scenario", "terrain", "pairs", "seed", "arm",
    "planners", "metrics", "time_limit", "seconds"}``: ``rows`` from :func:`table`,
    ``comparisons`` from :func:`compare_to_first`, ``runs`` the study's rows
    (:data:`planners.study_results.ROW_COLUMNS`) plus ``start`` and ``goal`` lists.
    ``contact_model`` (``paper``, ``lateral``, ``cwc``) and ``inverse`` (``truncated``,
    ``smooth``) replace the scenario's.
    """
    from planners.study import study_from_dict
    from planners.study_run import run_study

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


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def _pair(run: dict[str, Any]) -> tuple[Any, Any]:
    """A run's start/goal pair across labels: (terrain, pair index)."""
    return run.get("terrain"), run["pair"]


def _reached_pairs(runs: list[dict[str, Any]], label: str) -> set[tuple[Any, Any]]:
    return {_pair(r) for r in runs if r["label"] == label and r["status"] == "reached"}


def table(runs: list[dict[str, Any]], labels: Sequence[str], n_pairs: int | None = None
          ) -> list[dict[str, Any]]:
    """One row per planner and metric (``labels`` order).

    A run's pair is its ``terrain`` (when it has one) and ``pair``; runs with status
    ``error`` (a failed study job) count among ``pairs`` and ``statuses`` only. ``n_pairs``
    is not used (the pairs are the runs').

    Keys: ``label``, ``planner``, ``metric``, ``pairs``, ``reached``, ``mean_path_length``
    and ``mean_duration`` (reached runs, None if none), ``mean_min_normalized_fac`` (over the
    pairs every label reached, None if none), ``mean_min_normalized_fac_all_runs``,
    ``share_hitting_fac_0``, ``median_planning_seconds``, ``max_planning_seconds``,
    ``median_first_path_seconds`` (reached search runs; None otherwise), ``statuses``,
    ``missed`` (:func:`why_missed` -> runs).
    """
    everyone: set[tuple[Any, Any]] | None = None
    for label in labels:
        reached = _reached_pairs(runs, label)
        everyone = reached if everyone is None else everyone & reached
    everyone = everyone or set()
    rows = []
    for label in labels:
        mine = [r for r in runs if r["label"] == label]
        if not mine:
            raise InputError(f"no sweep runs for {label!r}")
        planned = [r for r in mine if r["status"] != "error"]
        reached = [r for r in planned if r["status"] == "reached"]
        seconds = [r["planning_seconds"] for r in planned if r.get("planning_seconds")
                   is not None]
        first = [r["first_path_seconds"] for r in reached if r.get("first_path_seconds")
                 is not None]
        least = [r["min_normalized_fac"] for r in planned]
        rows.append({
            "label": label, "planner": mine[0]["planner"], "metric": mine[0]["metric"],
            "pairs": len(mine), "reached": len(reached),
            "mean_path_length": _mean([r["path_length"] for r in reached]),
            "mean_duration": _mean([r["duration"] for r in reached]),
            "mean_min_normalized_fac": _mean([r["min_normalized_fac"] for r in planned
                                              if _pair(r) in everyone]),
            "mean_min_normalized_fac_all_runs": _mean(least),
            "share_hitting_fac_0": float(np.mean([v == 0 for v in least])) if least else None,
            "median_planning_seconds": float(np.median(seconds)) if seconds else None,
            "max_planning_seconds": float(np.max(seconds)) if seconds else None,
            "median_first_path_seconds": float(np.median(first)) if first else None,
            "statuses": {s: sum(r["status"] == s for r in mine)
                         for s in sorted({r["status"] for r in mine})},
            "missed": {w: sum(r.get("why") == w for r in mine)
                       for w in sorted({r["why"] for r in mine if r.get("why")})},
        })
    return rows


def compare_to_first(runs: list[dict[str, Any]], labels: Sequence[str]) -> list[dict[str, Any]]:
    """Every other label against the first on the pairs both reached.

    Keys ``first``, ``other``, ``pairs_both_reached``, ``first_mean_min_normalized_fac``,
    ``other_mean_min_normalized_fac`` (None when no pair), ``first_higher_or_equal`` (pairs
    where the first's least FAC is at least the other's).
    """
    first, out = labels[0], []
    least = {(r["label"], _pair(r)): r["min_normalized_fac"] for r in runs}
    for other in labels[1:]:
        both = sorted(_reached_pairs(runs, first) & _reached_pairs(runs, other), key=str)
        out.append({
            "first": first, "other": other, "pairs_both_reached": len(both),
            "first_mean_min_normalized_fac": _mean([least[(first, p)] for p in both]),
            "other_mean_min_normalized_fac": _mean([least[(other, p)] for p in both]),
            "first_higher_or_equal": sum(least[(first, p)] >= least[(other, p)] for p in both),
        })
    return out


def _format_rows(header: str, rows: Sequence[dict[str, Any]], runs: Sequence[dict[str, Any]],
                 comparisons: Sequence[dict[str, Any]]) -> str:
    def number(value: float | None, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    width = max([16] + [len(row["label"]) + 2 for row in rows])
    lines = [header,
             f"{'planner':<{width}}{'reached':>8}{'path m':>8}{'time s':>8}{'minFAC':>8}"
             f"{'FAC 0':>7}{'plan s':>8}{'max s':>7}{'1st s':>7}  statuses"]
    for row in rows:
        statuses = ", ".join(f"{k} {v}" for k, v in row["statuses"].items())
        lines.append(f"{row['label']:<{width}}{row['reached']:>4}/{row['pairs']:<3}"
                     f"{number(row['mean_path_length'], '.2f'):>8}"
                     f"{number(row['mean_duration'], '.1f'):>8}"
                     f"{number(row['mean_min_normalized_fac'], '.3f'):>8}"
                     f"{number(row['share_hitting_fac_0'], '>7.0%'):>7}"
                     f"{number(row['median_planning_seconds'], '.1f'):>8}"
                     f"{number(row['max_planning_seconds'], '.1f'):>7}"
                     f"{number(row['median_first_path_seconds'], '.1f'):>7}  {statuses}")
    lines.append("minFAC: mean over the pairs every planner reached of a run's least normalised "
                 "FAC; plan s: median")
    for row in rows:
        if row["missed"]:
            missed = ", ".join(f"{k} {v}" for k, v in row["missed"].items())
            pairs = [r["pair"] for r in runs if r["label"] == row["label"] and r.get("why")]
            lines.append(f"{row['label']} missed: {missed}" + (f" (pairs {pairs})" if pairs
                                                                  else ""))
    for c in comparisons:
        lines.append(f"{c['first']} vs {c['other']} on the {c['pairs_both_reached']} pairs both "
                     f"reached: mean least FAC {number(c['first_mean_min_normalized_fac'], '.3f')}"
                     f" vs {number(c['other_mean_min_normalized_fac'], '.3f')}, "
                     f"{c['first']} at least as high on {c['first_higher_or_equal']}")
    return "\n".join(lines)


def format_table(result: dict[str, Any]) -> str:
    """The readable table of a :func:`sweep` result."""
    header = (f"{result['scenario']} ({result['terrain']}, {result['contact_model']} model, "
              f"{result.get('inverse', 'truncated')} inverse), arm {result['arm']}: "
              f"{result['pairs']} pairs, seed {result['seed']}, time limit "
              f"{result['time_limit']:g} s, {result['seconds']:.0f} s in all")
    return _format_rows(header, result["rows"], result.get("runs", ()), result["comparisons"])


def format_study(result: StudyResult) -> str:
    """The readable table of a study's result (:func:`planners.study_run.run_study`)."""
    study = result.study
    settings = study.scenario_settings()
    pairs = (f"{len(study.pairs)} pairs" + (f" (seed {study.pair_draw['seed']})"
                                             if study.pair_draw else ""))
    budget = (f"time limit {settings.planner.time_limit:g} s"
              + (f", {settings.planner.max_expansions} expansions"
                 if settings.planner.max_expansions else ""))
    header = (f"study {study.name}: scenario {settings.name}, {len(study.terrains)} "
              f"terrain(s) ({'; '.join(study.terrains)}), {pairs}, models "
              f"{', '.join(study.contact_models)}, arms {', '.join(study.arm_labels)}, {budget}"
              f"\n{len(result.rows)} of {result.jobs} jobs finished ({result.resumed} from an "
              f"earlier run, {result.failed} failed), {result.workers} at once, "
              f"{result.seconds:.0f} s"
              + (f" (Ray start-up {result.ray_startup_seconds:.1f} s)"
                 if result.ray_startup_seconds is not None else "")
              + (" - interrupted" if result.interrupted else ""))
    return _format_rows(header, result.summary, result.rows, result.comparisons)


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
    """The options of ``mm-fac sweep`` and ``python -m planners.sweep`` (the same)."""
    parser.add_argument("study", nargs="?", default=None,
                        help="study file (.toml, see planners.study); the options below replace "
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
    parser.add_argument("--workers", type=_int_at_least("--workers", 1), default=1,
                        help="jobs at once: 1 in this process, N > 1 on a local Ray instance "
                             "(pip install '.[ray]') (default: 1)")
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
    import tomllib

    data: dict[str, Any] = {}
    source, base = "", None
    if args.study is not None:
        file = pathlib.Path(args.study)
        if not file.is_file():
            raise InputError(f"no study file at {file}")
        try:
            data = tomllib.loads(file.read_text())
        except tomllib.TOMLDecodeError as error:
            raise InputError(f"study file {file} is not valid TOML: {error}") from None
        source, base = str(file), file.parent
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
    from mm_fac.cli_args import EXIT_INTERRUPTED, print_json
    from planners.study import study_from_dict
    from planners.study_run import run_study

    data, source, base = study_data(args)
    study = study_from_dict(data, source, base)
    if args.out is None and not args.json:
        print("note: results are not kept; give --out DIR to keep every job as it finishes "
              "and to resume", file=sys.stderr)
    result = run_study(study, args.out, args.workers, args.address, args.resume, args.quiet,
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
    parser = Parser(prog="python -m planners.sweep", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    return run_command(parser.prog, lambda: run_args(args))


if __name__ == "__main__":
    raise SystemExit(main())
