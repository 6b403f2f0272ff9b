"""A study's rows as an OMPL benchmark database (``benchmark.db``), for Planner Arena.

OMPL's ``ompl_benchmark_statistics.py`` turns benchmark logs into an SQLite database that
Planner Arena (plannerarena.org, ``pip install plannerarena``) reads. This module writes the
same tables straight from a study's rows (no log in between):

``experiments``
    One per (terrain, contact model): OMPL's columns (``name``, ``totaltime`` [s],
    ``timelimit`` [s], ``memorylimit`` [MB, 0: none], ``runcount`` (pairs), ``version``,
    ``hostname``, ``cpuinfo``, ``date``, ``seed``, ``setup``: the study's definition as JSON)
    and, as OMPL adds a log's experiment properties, ``study``, ``terrain`` and
    ``contact_model`` (Planner Arena offers the columns after OMPL's as problem parameters).
``plannerConfigs``
    One per planner configuration: ``name`` is the planner, then the metric and the arm
    variant where the study varies them (the study's label without the contact model, which
    the experiment holds); ``settings`` its settings, ``KEY = VALUE;`` each (OMPL's layout).
``runs``
    One per job: ``experimentid``, ``plannerid``, OMPL's standard properties ``time``
    (planning time [s]), ``solved`` (reached the goal), ``approximate_solution`` (a partial
    path, not to the goal), ``status`` (OMPL's ``PlannerStatus`` enum value, see ``enums``),
    ``solution_length`` (path length [m]), and ours: ``study_status`` (our status name),
    ``job``, ``label``, ``pair``, ``min_normalized_fac``, ``mean_normalized_fac`` [-],
    ``duration`` [s], ``min_tipover_margin`` [N rad], ``min_ssm``, ``min_nesm`` [m],
    ``min_tipping_energy`` [J], ``min_N`` [N], ``max_T_minus_rhoN`` [N],
    ``steps``, ``first_path_seconds`` [s], ``job_seconds`` [s], ``stopped_by``.
``progress``
    A run's anytime progress (``runid``, ``time`` [s], ``best_cost``, ``expansions``,
    ``floor``): one sample per path the search kept (``metadata["solutions"]`` of its
    trajectory); empty, but present, for planners that record none.
``enums``
    ``status``: OMPL's ``PlannerStatus`` descriptions by value.

The file is written to a temporary file in the same folder and moved over ``path``
(:func:`os.replace`): a reader never sees half a database.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import pathlib
import platform
import socket
import sqlite3
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

import mm_fac
from mm_fac.files import atomic_path
from planners.studies.definition import Study, run_label

STATUS_ENUM: tuple[str, ...] = (
    "Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
    "Approximate solution", "Exact solution", "Crash", "Abort", "Infeasible")
"""OMPL's ``ompl::base::PlannerStatus`` descriptions, indexed by the enum's value."""

STATUS_VALUES: dict[str, int] = {
    "reached": 6, "timeout": 4, "max_steps": 4, "exhausted": 9, "no_feasible_control": 9,
    "infeasible": 9, "start_unstable": 1, "out_of_map": 2, "error": 7, "interrupted": 8}
"""Our status names -> OMPL's enum values (anything else: 0, unknown)."""

_SCHEMA = """
CREATE TABLE experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
    totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
    version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
    date DATETIME, seed VARCHAR(24), setup TEXT,
    study TEXT, terrain TEXT, contact_model TEXT);
CREATE TABLE plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE enums
    (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    time REAL, solved BOOLEAN, approximate_solution BOOLEAN, status ENUM,
    solution_length REAL, study_status TEXT, job TEXT, label TEXT, pair INTEGER,
    min_normalized_fac REAL, mean_normalized_fac REAL, duration REAL,
    min_tipover_margin REAL, min_ssm REAL, min_nesm REAL, min_tipping_energy REAL,
    min_N REAL, max_T_minus_rhoN REAL, steps INTEGER,
    first_path_seconds REAL, job_seconds REAL, stopped_by TEXT,
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE progress
    (runid INTEGER, time REAL, best_cost REAL, expansions INTEGER, floor REAL,
    PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""

RUN_COPIED: tuple[str, ...] = (
    "job", "label", "pair", "min_normalized_fac", "mean_normalized_fac", "duration",
    "min_tipover_margin", "min_ssm", "min_nesm", "min_tipping_energy", "min_N",
    "max_T_minus_rhoN", "steps", "first_path_seconds",
    "job_seconds", "stopped_by")
"""Row columns copied into ``runs`` under their own names."""


def _number(value: Any) -> Any:
    """None for missing, NaN or infinite values (OMPL's reader stores those as NULL)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    return value


def config_name(study: Study, row: Mapping[str, Any]) -> str:
    """A row's planner configuration: its label without the model (its experiment's)."""
    return run_label(study, str(row["planner"]), str(row["metric"]),
                     str(row["contact_model"]), str(row["arm"]), with_model=False)


def config_settings(study: Study, row: Mapping[str, Any]) -> str:
    """The settings string of a row's configuration: ``KEY = VALUE;`` per setting."""
    settings: dict[str, Any] = {}
    planner = study.scenario_settings().planner
    if dataclasses.is_dataclass(planner):
        for item in dataclasses.fields(planner):
            settings[item.name] = getattr(planner, item.name)
    settings.update(planner=row["planner"], metric=row["metric"], arm=row["arm"],
                    arm_label=study.arm_labels[study.arms.index(row["arm"])])
    return "".join(f"{key} = {value};" for key, value in settings.items())


def solutions_of(folder: str | pathlib.Path, row: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The paths a job's planner kept (``metadata["solutions"]`` of ``jobs/ID.npz``), or [].

    Reads only the trajectory's metadata; a missing or unreadable file gives [].
    """
    if not row.get("trajectory"):
        return []
    try:
        with np.load(pathlib.Path(folder) / row["trajectory"], allow_pickle=False) as data:
            meta = json.loads(str(data["metadata"]))
    except (OSError, ValueError, KeyError):
        return []
    return list(meta.get("solutions") or [])


def progress_samples(solutions: Sequence[Mapping[str, Any]]
                     ) -> list[tuple[float, float | None, int | None, float | None]]:
    """``(time [s], best_cost, expansions, floor)`` per kept path, in time order.

    The search's first pass times its paths from the plan's start; each raised floor is a new
    pass timed from its own start, so its times are offset by the last time before it (a lower
    bound on the true time: the pass began no earlier). ``best_cost`` is the cost (the
    search's objective: duration [s] plus its stability penalty) of the path kept then; under
    a raised floor the kept path is the safer one, so it may rise.
    """
    samples: list[tuple[float, float | None, int | None, float | None]] = []
    offset, last_floor, last_time = 0.0, None, 0.0
    for solution in solutions:
        floor = _number(solution.get("floor"))
        if floor != last_floor:
            offset, last_floor = last_time, floor
        seconds = _number(solution.get("seconds"))
        if seconds is None:
            continue
        last_time = max(last_time, offset + float(seconds))
        expansions = solution.get("expansions")
        samples.append((last_time, _number(solution.get("cost")),
                        None if expansions is None else int(expansions), floor))
    return samples


def write_benchmark_db(path: str | pathlib.Path, study: Study,
                       rows: Sequence[Mapping[str, Any]],
                       progress: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
                       hostname: str | None = None,
                       date: str | None = None) -> pathlib.Path:
    """Write ``rows`` (one per finished job) as an OMPL benchmark database at ``path``.

    ``progress``: job id -> the paths its planner kept (:func:`solutions_of`); jobs absent
    have no progress rows. ``hostname`` and ``date`` (ISO 8601) default to this machine and
    now. Replaces ``path`` atomically; returns it.
    """
    target = pathlib.Path(path)
    with atomic_path(target) as temp:
        connection = sqlite3.connect(temp)
        try:
            _fill(connection, study, rows, progress or {}, hostname or socket.gethostname(),
                  date or datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"))
            connection.commit()
        finally:
            connection.close()
    return target


def _fill(connection: sqlite3.Connection, study: Study, rows: Sequence[Mapping[str, Any]],
          progress: Mapping[str, Sequence[Mapping[str, Any]]], hostname: str,
          date: str) -> None:
    cursor = connection.cursor()
    cursor.execute("PRAGMA foreign_keys = ON")
    cursor.executescript(_SCHEMA)
    cursor.executemany("INSERT INTO enums VALUES (?, ?, ?)",
                       [("status", value, text) for value, text in enumerate(STATUS_ENUM)])
    settings = study.scenario_settings()
    seed = (study.pair_draw or {}).get("seed", getattr(settings.planner, "seed", None))
    setup = json.dumps(study.definition(), sort_keys=True, default=str)
    version = f"mm_fac {mm_fac.__version__}"
    cpuinfo = platform.processor() or platform.machine() or None
    experiments: dict[tuple[str, str], int] = {}
    for terrain in study.terrains:
        for model in study.contact_models:
            mine = [r for r in rows if r["terrain"] == terrain and r["contact_model"] == model]
            if not mine:
                continue
            cursor.execute(
                "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, "
                "version, hostname, cpuinfo, date, seed, setup, study, terrain, contact_model)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (f"{study.name}: {terrain}, {model}",
                 sum(_number(r.get("job_seconds")) or 0.0 for r in mine),
                 _number(settings.planner.time_limit), 0.0, len(study.pairs), version,
                 hostname, cpuinfo, date, None if seed is None else str(seed), setup,
                 study.name, terrain, model))
            experiments[terrain, model] = int(cursor.lastrowid or 0)
    configs: dict[str, int] = {}
    for row in rows:
        name = config_name(study, row)
        if name not in configs:
            cursor.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)",
                           (name, config_settings(study, row)))
            configs[name] = int(cursor.lastrowid or 0)
    columns = ("experimentid", "plannerid", "time", "solved", "approximate_solution",
               "status", "solution_length", "study_status") + RUN_COPIED
    insert = (f"INSERT INTO runs ({', '.join(columns)}) "
              f"VALUES ({', '.join('?' * len(columns))})")
    for row in rows:
        status = row.get("status")
        length = _number(row.get("path_length"))
        solved = status == "reached"
        cursor.execute(insert, (
            experiments[row["terrain"], row["contact_model"]], configs[config_name(study, row)],
            _number(row.get("planning_seconds")), int(solved),
            int(not solved and status != "error" and bool(length)),
            STATUS_VALUES.get(str(status), 0), length, status,
            *(_number(row.get(k)) for k in RUN_COPIED)))
        run_id = int(cursor.lastrowid or 0)
        samples = progress_samples(progress.get(str(row["job"]), ()))
        cursor.executemany(
            "INSERT OR IGNORE INTO progress (runid, time, best_cost, expansions, floor) "
            "VALUES (?, ?, ?, ?, ?)", [(run_id, *sample) for sample in samples])
