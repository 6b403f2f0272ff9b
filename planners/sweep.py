"""A sweep: any set of planners on the same seeded start/goal pairs, one table.

``python -m planners.sweep [--pairs 30] [--seed 0] [--scenario paper_base_1]
[--planners search,greedy,ompl-rrt] [--metrics fac] [--arm none] [--time-limit 10] [--out DIR]
[--json] [--quiet]``

Draws seeded random start/goal pairs (at least ``min_distance`` apart, random start heading,
at rest) in the scenario's workspace and plans every pair with every planner
(:data:`planners.config.PLANNER_NAMES`) and node metric asked for, the robot variant ``arm``
(``none``: the base alone; ``free``; ``locked:PHI1_DEG,PHI2_DEG``), the scenario's settings
otherwise, ``time_limit`` [s] for the search and OMPL. The default planners are ``search``,
``greedy`` and, when the ``[ompl]`` extra is installed, ``ompl-rrt``.

The table has one row per planner and metric: reached pairs, mean path length and duration
of the reached runs, the mean of the least normalised FAC of a run over the pairs every row
reached, planning time (median, max; and the search's time to its first path), statuses.
Below it, for every other row against the first, the mean least FAC on the pairs both
reached, and why each row missed the pairs it missed (:func:`why_missed`: the start, the goal
region, or the planner). ``--json`` prints the result without its per-run entries
(``runs``); ``--out DIR`` writes everything to ``DIR/sweep.json`` (atomically). Bad input is
a one-line error, exit 2.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import pathlib
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mm_fac.cli_args import Parser, finite_float, run_command
from mm_fac.contact import CONTACT_MODELS, INVERSES, ContactModel
from mm_fac.errors import InputError
from mm_fac.files import write_text_atomic
from mm_fac.robot import Robot
from mm_fac.stability import default_grid
from mm_fac.state import State
from mm_fac.terrain import Terrain
from planners.config import PLANNER_NAMES
from planners.expansion import stable_states
from planners.metrics import METRICS
from planners.runs import parse_arm, robot_and_start, run_plan, summary
from planners.scenario import Scenario, load_scenario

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


def _label(planner: str, metric: str, metrics: Sequence[str]) -> str:
    return planner if len(metrics) == 1 else f"{planner} {metric}"


def _check_names(planners: Sequence[str], metrics: Sequence[str]) -> None:
    unknown = [p for p in planners if p not in PLANNER_NAMES]
    if unknown or not planners:
        raise InputError(f"sweep planners must be among {list(PLANNER_NAMES)}, got "
                         f"{list(planners)}")
    wrong = [m for m in metrics if m not in METRICS]
    if wrong or not metrics:
        raise InputError(f"sweep metrics must be among {list(METRICS)}, got {list(metrics)}")
    if any(p.startswith("ompl") for p in planners):
        from planners.ompl_peer import import_ompl

        import_ompl(next(p for p in planners if p.startswith("ompl")))  # the extra's error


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
    """Plan every pair with every planner and metric; the table and the runs.

    Returns ``{"rows": [...], "comparisons": [...], "runs": [...], "scenario", "terrain",
    "pairs", "seed", "arm", "planners", "metrics", "time_limit", "seconds"}``: ``rows`` from
    :func:`table`, ``comparisons`` from :func:`compare_to_first`, ``runs`` one
    :func:`planners.runs.summary` per plan plus ``pair``, ``start``, ``goal``,
    ``first_path_seconds`` (the search's time to its first path, else None),
    ``goal_stable_share`` (:func:`goal_stability`) and, if it did not reach, ``why``
    (:func:`why_missed`). ``contact_model`` (``paper``, ``lateral``) and ``inverse``
    (``truncated``, ``smooth``) replace the scenario's.
    """
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, int | np.integer) or n_pairs < 1:
        raise InputError(f"the sweep needs at least one start/goal pair, got {n_pairs!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"the sweep's seed must be an integer >= 0, got {seed!r}")
    planners = tuple(default_planners() if planners is None else planners)
    metrics = tuple(metrics)
    _check_names(planners, metrics)
    parse_arm(arm)
    settings = scenario if time_limit is None else scenario.with_planner(time_limit=time_limit)
    if contact_model is not None:
        settings = settings.with_planner(contact_model=contact_model)
    if inverse is not None:
        settings = settings.with_planner(inverse=inverse)
    robot = robot_and_start(settings, arm)[0]
    terrain = settings.terrain()
    runs: list[dict[str, Any]] = []
    began = time.perf_counter()
    for i, (start, goal) in enumerate(random_pairs(int(n_pairs), int(seed))):
        goal_share = goal_stability(robot, terrain, goal, settings.planner.contact)
        for planner in planners:
            variant = replace(settings.with_planner(planner=planner), start=start, goal=goal,
                              name=f"{scenario.name}_pair{i}")
            for metric in metrics:
                trajectory = run_plan(variant, metric, arm, quiet=quiet, terrain=terrain)
                run = summary(_label(planner, metric, metrics), trajectory)
                solutions = trajectory.metadata.get("solutions") or []
                run.update(pair=i, start=list(start), goal=list(goal),
                           first_path_seconds=solutions[0]["seconds"] if solutions else None,
                           goal_stable_share=goal_share)
                if run["status"] != "reached":
                    run["why"] = why_missed(run)
                runs.append(run)
    labels = [_label(p, m, metrics) for p in planners for m in metrics]
    return {"rows": table(runs, labels, int(n_pairs)),
            "comparisons": compare_to_first(runs, labels),
            "runs": runs, "scenario": scenario.name, "terrain": scenario.terrain_spec,
            "pairs": int(n_pairs), "seed": int(seed), "arm": arm, "planners": list(planners),
            "metrics": list(metrics), "time_limit": settings.planner.time_limit,
            "contact_model": settings.planner.contact.name,
            "inverse": settings.planner.contact.inverse,
            "seconds": time.perf_counter() - began}


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def _reached_pairs(runs: list[dict[str, Any]], label: str) -> set[int]:
    return {r["pair"] for r in runs if r["label"] == label and r["status"] == "reached"}


def table(runs: list[dict[str, Any]], labels: Sequence[str], n_pairs: int
          ) -> list[dict[str, Any]]:
    """One row per planner and metric (``labels`` order).

    Keys: ``label``, ``planner``, ``metric``, ``pairs``, ``reached``, ``mean_path_length``
    and ``mean_duration`` (reached runs, None if none), ``mean_min_normalized_fac`` (over the
    pairs every label reached, None if none), ``mean_min_normalized_fac_all_runs``,
    ``share_hitting_fac_0``, ``median_planning_seconds``, ``max_planning_seconds``,
    ``median_first_path_seconds`` (reached search runs; None otherwise), ``statuses``,
    ``missed`` (:func:`why_missed` -> runs).
    """
    everyone = set(range(n_pairs))
    for label in labels:
        everyone &= _reached_pairs(runs, label)
    rows = []
    for label in labels:
        mine = [r for r in runs if r["label"] == label]
        if not mine:
            raise InputError(f"no sweep runs for {label!r}")
        reached = [r for r in mine if r["status"] == "reached"]
        seconds = [r["planning_seconds"] for r in mine]
        first = [r["first_path_seconds"] for r in reached if r.get("first_path_seconds")
                 is not None]
        rows.append({
            "label": label, "planner": mine[0]["planner"], "metric": mine[0]["metric"],
            "pairs": len(mine), "reached": len(reached),
            "mean_path_length": _mean([r["path_length"] for r in reached]),
            "mean_duration": _mean([r["duration"] for r in reached]),
            "mean_min_normalized_fac": _mean([r["min_normalized_fac"] for r in mine
                                              if r["pair"] in everyone]),
            "mean_min_normalized_fac_all_runs": _mean([r["min_normalized_fac"] for r in mine]),
            "share_hitting_fac_0": float(np.mean([r["min_normalized_fac"] == 0 for r in mine])),
            "median_planning_seconds": float(np.median(seconds)),
            "max_planning_seconds": float(np.max(seconds)),
            "median_first_path_seconds": float(np.median(first)) if first else None,
            "statuses": {s: sum(r["status"] == s for r in mine)
                         for s in sorted({r["status"] for r in mine})},
            "missed": {w: sum(r.get("why") == w for r in mine)
                       for w in sorted({r["why"] for r in mine if "why" in r})},
        })
    return rows


def compare_to_first(runs: list[dict[str, Any]], labels: Sequence[str]) -> list[dict[str, Any]]:
    """Every other label against the first on the pairs both reached.

    Keys ``first``, ``other``, ``pairs_both_reached``, ``first_mean_min_normalized_fac``,
    ``other_mean_min_normalized_fac`` (None when no pair), ``first_higher_or_equal`` (pairs
    where the first's least FAC is at least the other's).
    """
    first, out = labels[0], []
    least = {(r["label"], r["pair"]): r["min_normalized_fac"] for r in runs}
    for other in labels[1:]:
        both = sorted(_reached_pairs(runs, first) & _reached_pairs(runs, other))
        out.append({
            "first": first, "other": other, "pairs_both_reached": len(both),
            "first_mean_min_normalized_fac": _mean([least[(first, p)] for p in both]),
            "other_mean_min_normalized_fac": _mean([least[(other, p)] for p in both]),
            "first_higher_or_equal": sum(least[(first, p)] >= least[(other, p)] for p in both),
        })
    return out


def format_table(result: dict[str, Any]) -> str:
    """The readable table :func:`main` prints."""

    def number(value: float | None, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    lines = [f"{result['scenario']} ({result['terrain']}, {result['contact_model']} model, "
             f"{result.get('inverse', 'truncated')} inverse), "
             f"arm {result['arm']}: "
             f"{result['pairs']} pairs, seed {result['seed']}, time limit "
             f"{result['time_limit']:g} s, {result['seconds']:.0f} s in all",
             f"{'planner':<16}{'reached':>8}{'path m':>8}{'time s':>8}{'minFAC':>8}"
             f"{'FAC 0':>7}{'plan s':>8}{'max s':>7}{'1st s':>7}  statuses"]
    for row in result["rows"]:
        statuses = ", ".join(f"{k} {v}" for k, v in row["statuses"].items())
        lines.append(f"{row['label']:<16}{row['reached']:>4}/{row['pairs']:<3}"
                     f"{number(row['mean_path_length'], '.2f'):>8}"
                     f"{number(row['mean_duration'], '.1f'):>8}"
                     f"{number(row['mean_min_normalized_fac'], '.3f'):>8}"
                     f"{row['share_hitting_fac_0']:>7.0%}"
                     f"{row['median_planning_seconds']:>8.1f}"
                     f"{row['max_planning_seconds']:>7.1f}"
                     f"{number(row['median_first_path_seconds'], '.1f'):>7}  {statuses}")
    lines.append("minFAC: mean over the pairs every planner reached of a run's least normalised "
                 "FAC; plan s: median")
    for row in result["rows"]:
        if row["missed"]:
            missed = ", ".join(f"{k} {v}" for k, v in row["missed"].items())
            pairs = [r["pair"] for r in result.get("runs", ()) if r["label"] == row["label"]
                     and "why" in r]
            lines.append(f"{row['label']} missed: {missed}" + (f" (pairs {pairs})" if pairs
                                                                  else ""))
    for c in result["comparisons"]:
        lines.append(f"{c['first']} vs {c['other']} on the {c['pairs_both_reached']} pairs both "
                     f"reached: mean least FAC {number(c['first_mean_min_normalized_fac'], '.3f')}"
                     f" vs {number(c['other_mean_min_normalized_fac'], '.3f')}, "
                     f"{c['first']} at least as high on {c['first_higher_or_equal']}")
    return "\n".join(lines)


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
    def parse(text: str) -> tuple[str, ...]:
        values = tuple(v.strip() for v in text.split(",") if v.strip())
        if not values:
            raise argparse.ArgumentTypeError(f"{name} needs at least one name")
        return values

    parse.__name__ = name
    return parse


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry; returns the exit code (2 for bad input, 130 for Ctrl-C)."""
    parser = Parser(prog="python -m planners.sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=_int_at_least("--pairs", 1), default=30,
                        help="random start/goal pairs (default: %(default)s)")
    parser.add_argument("--seed", type=_int_at_least("--seed", 0), default=0,
                        help="seed of the pairs (default: %(default)s)")
    parser.add_argument("--scenario", default="paper_base_1",
                        help="terrain, robot and planner settings to use: a shipped name or a "
                             ".toml file (default: %(default)s)")
    parser.add_argument("--planners", type=_names("--planners"), default=None,
                        help=f"comma-separated, of {', '.join(PLANNER_NAMES)} (default: "
                             "search,greedy and ompl-rrt if installed)")
    parser.add_argument("--metrics", type=_names("--metrics"), default=("fac",),
                        help=f"comma-separated node metrics, of {', '.join(METRICS)} "
                             "(default: fac)")
    parser.add_argument("--arm", default="none",
                        help="none | free | locked:PHI1_DEG,PHI2_DEG (default: none)")
    parser.add_argument("--time-limit", type=finite_float("--time-limit"), default=None,
                        help="per plan, search and OMPL [s] (default: the scenario's, 10)")
    parser.add_argument("--contact-model", choices=CONTACT_MODELS, default=None,
                        help="contact model (default: the scenario's)")
    parser.add_argument("--inverse", choices=INVERSES, default=None,
                        help="how A is inverted (default: the scenario's)")
    parser.add_argument("--out", default=None, help="write sweep.json into this folder")
    parser.add_argument("--json", action="store_true",
                        help="print the result (without the per-run entries) as one JSON object")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)

    def run() -> int:
        scenario = load_scenario(args.scenario)
        folder = pathlib.Path(args.out) if args.out else None
        if folder is not None and folder.exists() and not folder.is_dir():
            raise InputError(f"--out {args.out!r} exists and is not a folder")
        if args.planners is None and "ompl-rrt" not in default_planners():
            print("note: ompl-rrt left out (pip install '.[ompl]' to include it)",
                  file=sys.stderr)
        result = sweep(scenario, args.pairs, args.seed, args.planners, args.metrics, args.arm,
                       args.time_limit, args.quiet, args.contact_model, args.inverse)
        written = None if folder is None else write_text_atomic(
            folder / "sweep.json", json.dumps(result, indent=2) + "\n")
        if args.json:
            print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
            return 0
        print(format_table(result))
        if written is not None:
            print(f"wrote {written}")
        return 0

    return run_command(parser.prog, run)


if __name__ == "__main__":
    raise SystemExit(main())
