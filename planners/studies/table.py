"""The study table: one row per label over a study's rows, comparisons, why runs missed.

:func:`table` and :func:`compare_to_first` summarise a study's rows
(:mod:`planners.studies.runner`); :func:`format_rows` prints them; :func:`why_missed` tells
the start, the goal region and the planner apart, with :func:`goal_stability`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Terrain
from planners.algorithms.expansion import stable_states

GOAL_HEADINGS = 24
"""Headings a goal is tried with at rest (:func:`goal_stability`)."""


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
    and ``mean_duration`` (reached runs, None if none), ``mean_min_normalized_fac``,
    ``mean_min_ssm`` and ``mean_min_nesm`` [m] (the least along a run, averaged over the pairs
    every label reached, None if none), ``mean_min_normalized_fac_all_runs``,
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
            raise InputError(f"no study runs for {label!r}")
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
            **{f"mean_{key}": _mean([r[key] for r in planned if _pair(r) in everyone
                                     and r.get(key) is not None])
               for key in ("min_normalized_fac", "min_ssm", "min_nesm")},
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


def format_rows(header: str, rows: Sequence[dict[str, Any]], runs: Sequence[dict[str, Any]],
                 comparisons: Sequence[dict[str, Any]]) -> str:
    """The readable table: ``header``, one line per row of :func:`table`, the comparisons."""

    def number(value: float | None, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    width = max([16] + [len(row["label"]) + 2 for row in rows])
    lines = [header,
             f"{'planner':<{width}}{'reached':>8}{'path m':>8}{'time s':>8}{'minFAC':>8}"
             f"{'FAC 0':>7}{'minSSM':>8}{'minNESM':>8}{'plan s':>8}{'max s':>7}{'1st s':>7}"
             "  statuses"]
    for row in rows:
        statuses = ", ".join(f"{k} {v}" for k, v in row["statuses"].items())
        lines.append(f"{row['label']:<{width}}{row['reached']:>4}/{row['pairs']:<3}"
                     f"{number(row['mean_path_length'], '.2f'):>8}"
                     f"{number(row['mean_duration'], '.1f'):>8}"
                     f"{number(row['mean_min_normalized_fac'], '.3f'):>8}"
                     f"{number(row['share_hitting_fac_0'], '>7.0%'):>7}"
                     f"{number(row['mean_min_ssm'], '.3f'):>8}"
                     f"{number(row['mean_min_nesm'], '.3f'):>8}"
                     f"{number(row['median_planning_seconds'], '.1f'):>8}"
                     f"{number(row['max_planning_seconds'], '.1f'):>7}"
                     f"{number(row['median_first_path_seconds'], '.1f'):>7}  {statuses}")
    lines.append("minFAC, minSSM [m], minNESM [m]: mean over the pairs every planner reached of "
                 "a run's least normalised FAC, static and energy stability margin; plan s: "
                 "median")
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
