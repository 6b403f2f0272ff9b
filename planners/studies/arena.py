"""Planner Arena's plots of an OMPL benchmark database (``benchmark.db``), from SQLite alone.

Planner Arena (plannerarena.org; ``pip install plannerarena``, a Shiny app) plots a benchmark
database interactively. This module reads the same tables with :mod:`sqlite3` and draws its
standard views for every experiment on one page, without a server:

- **performance**: the run attribute ``time`` [s] (planning time) per planner configuration as a
  box plot, with each run a point, and ``solution_length`` [m] likewise (solved runs);
- **status**: OMPL's ``PlannerStatus`` of the runs as stacked bars per planner configuration
  (the ``enums`` table's descriptions), Planner Arena's plot of an enum attribute;
- **progress**: the ``progress`` table's ``best_cost`` against ``time`` [s], one line per run,
  coloured by planner configuration (anytime planners only; others have no rows there).

It reads what Planner Arena reads (``plannerarena.database.load_database``): runs joined to
``plannerConfigs`` by ``plannerid`` and to ``experiments`` by ``experimentid``, and ``progress``
joined to runs by ``runid``. A database from OMPL's ``ompl_benchmark_statistics.py`` plots the
same way as ours (:mod:`planners.studies.benchmark_db`).
"""

from __future__ import annotations

import pathlib
import sqlite3
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from mm_fac.errors import InputError
from mm_fac.viz.figures.figure import PathLike, finish, new_figure
from planners.studies.figures import box_and_points

TABLES: tuple[str, ...] = ("experiments", "plannerConfigs", "enums", "runs", "progress")
"""The tables of an OMPL benchmark database, in the order OMPL's script creates them."""


@dataclass(frozen=True)
class BenchmarkDatabase:
    """An OMPL benchmark database read whole (:func:`read_benchmark_db`).

    Attributes
    ----------
    path : pathlib.Path
    counts : dict
        Table name -> row count, every table of the file (``sqlite_sequence`` aside).
    columns : dict
        Table name -> its column names, in order.
    experiments, planner_configs, runs, progress : list of dict
        The rows of ``experiments``, ``plannerConfigs``, ``runs`` (with ``experiment``: its
        experiment's name, ``planner``: its configuration's name) and ``progress`` (with
        ``planner`` and ``experimentid`` of its run).
    status : dict
        ``enums`` rows named ``status``: value -> description.
    """

    path: pathlib.Path
    counts: dict[str, int]
    columns: dict[str, list[str]]
    experiments: list[dict[str, Any]]
    planner_configs: list[dict[str, Any]]
    runs: list[dict[str, Any]]
    progress: list[dict[str, Any]]
    status: dict[int, str]


def read_benchmark_db(path: str | pathlib.Path) -> BenchmarkDatabase:
    """Read an OMPL benchmark database (ours or OMPL's) with :mod:`sqlite3`.

    Raises
    ------
    InputError
        No file at ``path``, not an SQLite database, or one without OMPL's tables.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise InputError(f"no benchmark database at {path}")
    try:
        db = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)  # read only
    except sqlite3.Error as error:
        raise InputError(f"{path} cannot be opened as SQLite: {error}") from None
    db.row_factory = sqlite3.Row
    try:
        try:
            names = [r[0] for r in db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE "
                "'sqlite_%' ORDER BY name")]
        except sqlite3.DatabaseError as error:
            raise InputError(f"{path} is not an SQLite database: {error}") from None
        missing = [t for t in TABLES if t not in names]
        if missing:
            raise InputError(f"{path} is not an OMPL benchmark database: it lacks the tables "
                             f"{', '.join(missing)}")
        counts = {t: int(db.execute(f'SELECT COUNT(*) FROM "{t}"').fetchone()[0])
                  for t in names}
        columns = {t: [r[1] for r in db.execute(f'PRAGMA table_info("{t}")')] for t in names}

        def rows(sql: str) -> list[dict[str, Any]]:
            return [dict(r) for r in db.execute(sql)]

        experiments = rows("SELECT * FROM experiments ORDER BY id")
        configs = rows("SELECT * FROM plannerConfigs ORDER BY id")
        runs = rows("SELECT runs.*, experiments.name AS experiment, plannerConfigs.name AS "
                    "planner FROM runs JOIN experiments ON runs.experimentid = experiments.id "
                    "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id")
        progress = rows("SELECT progress.*, runs.experimentid AS experimentid, "
                        "plannerConfigs.name AS planner FROM progress JOIN runs ON "
                        "progress.runid = runs.id JOIN plannerConfigs ON runs.plannerid = "
                        "plannerConfigs.id ORDER BY progress.runid, progress.time")
        status = {int(r["value"]): str(r["description"]) for r in db.execute(
            "SELECT value, description FROM enums WHERE name = 'status'")}
    finally:
        db.close()
    return BenchmarkDatabase(path, counts, columns, experiments, configs, runs, progress,
                             status)


def _planners(database: BenchmarkDatabase) -> list[str]:
    return list(dict.fromkeys(str(c["name"]) for c in database.planner_configs))


def plot_arena(database: BenchmarkDatabase | str | pathlib.Path,
               path: PathLike | None = None) -> Figure:
    """Planner Arena's views of every experiment in ``database`` (a row of panels each).

    Panels: planning ``time`` [s] (log scale) and ``solution_length`` [m] of solved runs per
    planner configuration, the runs' status as stacked shares, and ``best_cost`` over ``time``
    from ``progress`` (a note where no run recorded progress).
    """
    if not isinstance(database, BenchmarkDatabase):
        database = read_benchmark_db(database)
    if not database.runs:
        raise InputError(f"{database.path} holds no runs to plot")
    planners = _planners(database)
    colours = {p: f"C{k % 10}" for k, p in enumerate(planners)}
    experiments = [e for e in database.experiments
                   if any(r["experimentid"] == e["id"] for r in database.runs)]
    fig = new_figure(17.0, 0.8 + len(experiments) * (0.8 + 0.3 * len(planners)))
    axes = fig.subplots(len(experiments), 4, squeeze=False)
    y = np.arange(len(planners))[::-1].astype(float)
    statuses: list[int | None] = sorted({int(r["status"]) for r in database.runs
                                         if r["status"] is not None})
    if any(r["status"] is None for r in database.runs):
        statuses.append(None)  # a run without a status: its own bar, "no status"
    status_colours = {s: f"C{k % 10}" for k, s in enumerate(statuses)}
    for row, experiment in zip(axes, experiments, strict=True):
        runs = [r for r in database.runs if r["experimentid"] == experiment["id"]]

        def attribute(planner: str, key: str, solved_only: bool = False,
                      runs: list[dict[str, Any]] = runs) -> np.ndarray:
            return np.array([r[key] for r in runs if r["planner"] == planner
                             and r[key] is not None and (r["solved"] or not solved_only)],
                            float)

        times = [attribute(p, "time") for p in planners]
        box_and_points(row[0], times, y)
        if any(d.size for d in times) and all(np.all(d > 0) for d in times if d.size):
            row[0].set_xscale("log")
            row[0].xaxis.set_minor_formatter(NullFormatter())  # decades only: labels collide
        box_and_points(row[1], [attribute(p, "solution_length", solved_only=True)
                                for p in planners], y)
        row[1].set_xlabel("solution length [m] (solved runs)")
        left = np.zeros(len(planners))
        for status in statuses:
            shares = np.array([sum(r["status"] == status for r in runs if r["planner"] == p)
                               / max(1, sum(r["planner"] == p for r in runs))
                               for p in planners])
            name = ("no status" if status is None
                    else database.status.get(status, str(status)))
            row[2].barh(y, shares, left=left, color=status_colours[status], label=name)
            left += shares
        row[2].set_xlim(0, 1)
        row[2].set_xlabel("share of runs")
        for ax in row[:3]:
            ax.set_yticks(y, planners, fontsize=7)
        row[0].set_title(f"{experiment['name']} ({experiment.get('runcount')} runs per "
                         "planner)", fontsize=8, loc="left")
        row[2].set_title("status", fontsize=8)
        samples = [s for s in database.progress if s["experimentid"] == experiment["id"]]
        drawn: set[str] = set()
        for run_id in dict.fromkeys(s["runid"] for s in samples):
            mine = [s for s in samples if s["runid"] == run_id and s.get("best_cost") is not None]
            if not mine:
                continue
            planner = str(mine[0]["planner"])
            row[3].step([s["time"] for s in mine], [s["best_cost"] for s in mine], where="post",
                        color=colours[planner], alpha=0.7, marker=".", markersize=3,
                        label=None if planner in drawn else planner)
            drawn.add(planner)
        if drawn:
            row[3].set_xlabel("time [s]")
            row[3].set_ylabel("best cost")
            row[3].legend(fontsize=6, loc="upper right")
        else:
            row[3].text(0.5, 0.5, "no run recorded progress", ha="center", va="center",
                        transform=row[3].transAxes)
        row[3].set_title("progress", fontsize=8)
    axes[0][2].legend(fontsize=6, loc="lower right")
    return finish(fig, path)


def describe(database: BenchmarkDatabase) -> Mapping[str, Any]:
    """What a reader sees first (JSON-ready): tables with row counts and columns, experiments."""
    return {"path": str(database.path),
            "tables": {t: {"rows": database.counts[t], "columns": database.columns[t]}
                       for t in database.counts},
            "experiments": [{k: e[k] for k in ("id", "name", "runcount", "timelimit")}
                            for e in database.experiments],
            "planner_configs": _planners(database)}


__all__ = ["TABLES", "BenchmarkDatabase", "describe", "plot_arena", "read_benchmark_db"]
