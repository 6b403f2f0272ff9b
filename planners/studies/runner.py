"""Running a study: its jobs in this process or as Ray tasks, every result kept as it comes.

:func:`run_study` plans every job of a :class:`~planners.studies.definition.Study` that its
results folder (:class:`~planners.studies.results.ResultsFolder`) does not already hold, writes
each one as it finishes, and returns the rows in job order with the study table. ``workers=1``
(and no ``address``) runs in this process, without Ray, as does a study with a single job left
to plan; ``workers=N > 1`` starts a local Ray instance of ``N`` CPUs (``pip install '.[ray]'``;
the command line's default, every CPU, when Ray is installed: :func:`default_workers`);
``address`` joins a running Ray cluster (``ray start --head`` on one machine, ``ray start
--address HEAD:6379`` on the others). Each process builds a robot variant, scenario and terrain
once (:func:`run_job`'s cache) and a job is one plan; a job that raises records its error as a
row (status ``error``) and the study goes on; Ctrl-C, SIGTERM and SIGHUP stop cleanly (running
Ray tasks are cancelled, finished jobs stay written, Ray's processes end) and a rerun finishes
the rest.
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from mm_fac.errors import InputError
from mm_fac.processes import stop_signals
from mm_fac.robot.model import Robot
from mm_fac.trajectory import Trajectory
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Terrain
from planners.experiments.runs import robot_and_start, run_plan, summary
from planners.experiments.scenario import Scenario
from planners.studies.benchmark_db import solutions_of, write_benchmark_db
from planners.studies.definition import Job, Study, job_label
from planners.studies.results import ROW_COLUMNS, ResultsFolder
from planners.studies.table import (
    compare_to_first,
    format_rows,
    goal_stability,
    table,
    why_missed,
)

_CACHE: dict[Any, Any] = {}
"""Per process: scenarios, robot variants and terrains already built (:func:`run_job`)."""

_FIRST = ("search", "ompl-rrt", "ompl-kpiece", "ompl-est")
"""Planners whose jobs are handed out first: they run longest (a short tail at the end)."""


@dataclass
class StudyResult:
    """What :func:`run_study` returns.

    Attributes
    ----------
    rows : list of dict
        One per finished job, in job order (:data:`planners.studies.results.ROW_COLUMNS`).
    summary : list of dict
        The study table's rows (:func:`planners.studies.table.table`), one per label.
    comparisons : list of dict
        Every other label against the first (:func:`planners.studies.table.compare_to_first`).
    jobs, resumed, failed : int
        Jobs in the study, found finished in the folder, ended with an error.
    interrupted : bool
        Ctrl-C stopped the study before every job finished.
    seconds : float
        Wall-clock time of this run [s], Ray's start-up included.
    ray_startup_seconds : float or None
        Time to start or join Ray [s]; None in process.
    workers : int
        Jobs run at once.
    files : list of pathlib.Path
        Files written besides the jobs' own (tables, figures).
    """

    study: Study
    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    comparisons: list[dict[str, Any]]
    jobs: int
    resumed: int
    failed: int
    interrupted: bool
    seconds: float
    ray_startup_seconds: float | None
    workers: int
    files: list[pathlib.Path] = field(default_factory=list)

    def as_dict(self, with_rows: bool = True) -> dict[str, Any]:
        """JSON-ready: ``rows`` (with ``with_rows``), ``summary``, ``comparisons``, counts."""
        data: dict[str, Any] = {"rows": self.rows} if with_rows else {}
        data.update(summary=self.summary, comparisons=self.comparisons, study=self.study.name,
                    jobs=self.jobs, finished=len(self.rows), resumed=self.resumed,
                    failed=self.failed, interrupted=self.interrupted, seconds=self.seconds,
                    ray_startup_seconds=self.ray_startup_seconds, workers=self.workers,
                    files=[str(f) for f in self.files])
        return data


def default_workers() -> int:
    """Jobs at once by default: every CPU of this machine with Ray installed, else 1."""
    import importlib.util
    import os

    return (os.cpu_count() or 1) if importlib.util.find_spec("ray") is not None else 1


def _cached(key: Any, build: Callable[[], Any]) -> Any:
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def _context(study: Study, job: Job) -> tuple[Scenario, tuple[Robot, str], Terrain]:
    definition = study.definition()
    scenario_key = (study.scenario, definition["settings"])
    key = json.dumps({k: definition[k] for k in ("scenario", "settings", "planner_settings",
                                                 "time_limit", "max_expansions")},
                     sort_keys=True, default=str)
    settings = _cached(("scenario", key), study.scenario_settings)
    variant = _cached(("robot", scenario_key, job.arm),
                      lambda: robot_and_start(settings, job.arm)[::2])
    terrain = _cached(("terrain", job.terrain), lambda: parse_terrain(job.terrain))
    return settings, variant, terrain


def _finite(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _base_row(study: Study, job: Job) -> dict[str, Any]:
    return dict.fromkeys(ROW_COLUMNS) | {
            "job": job.id, "label": job_label(study, job), "terrain": job.terrain,
            "pair": job.pair, "start_x": job.start[0], "start_y": job.start[1],
            "start_heading": job.start[2], "goal_x": job.goal[0], "goal_y": job.goal[1],
            "planner": job.planner, "metric": job.metric, "contact_model": job.contact_model,
            "arm": job.arm, "error": None}


def run_job(study: Study, job: Job) -> tuple[dict[str, Any], Trajectory | None]:
    """Plan one job; its row and trajectory, or an error row (status ``error``) and None.

    Ctrl-C (``KeyboardInterrupt``, also a planner that returns ``interrupted``) propagates:
    an interrupted plan is not a result.
    """
    began = time.perf_counter()
    row = _base_row(study, job)
    try:
        settings, variant, terrain = _context(study, job)
        scenario = replace(settings.with_planner(planner=job.planner,
                                                 contact_model=job.contact_model),
                           terrain_spec=job.terrain, start=job.start, goal=job.goal,
                           name=f"{study.name}/{job.id}")
        trajectory = run_plan(scenario, job.metric, job.arm, terrain=terrain, variant=variant)
        if trajectory.status == "interrupted" or \
                trajectory.metadata.get("stopped_by") == "interrupted":
            raise KeyboardInterrupt
        row.update({k: v for k, v in summary(row["label"], trajectory).items()
                    if k not in ("label", "planner", "metric")})
        solutions = trajectory.metadata.get("solutions") or []
        row.update(stopped_by=trajectory.metadata.get("stopped_by"),
                   message=trajectory.metadata.get("message"),
                   fac_exact=bool(trajectory.metadata.get("fac_exact", True)),
                   first_path_seconds=solutions[0]["seconds"] if solutions else None,
                   goal_stable_share=goal_stability(variant[0], terrain, job.goal,
                                                    scenario.planner.contact))
        row["why"] = why_missed(row) if row["status"] != "reached" else None
    except KeyboardInterrupt:
        raise
    except Exception as error:  # noqa: BLE001 - a failed job is recorded, the study goes on
        trajectory = None
        row.update(status="error", error=f"{type(error).__name__}: {error}",
                   message=traceback.format_exc(limit=6))
    row["job_seconds"] = time.perf_counter() - began
    return {k: _finite(v) for k, v in row.items()}, trajectory


def _order(jobs: Sequence[Job]) -> list[Job]:
    return sorted(jobs, key=lambda j: j.planner not in _FIRST)


class _Progress:
    """A tqdm bar over jobs with the running reach rate (silent when ``quiet``)."""

    def __init__(self, total: int, rows: Sequence[dict[str, Any]], quiet: bool) -> None:
        self.reached = sum(r.get("status") == "reached" for r in rows)
        self.failed = sum(r.get("status") == "error" for r in rows)
        self.finished = len(rows)
        self.bar = None
        if not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=len(rows), desc="study", unit="job",
                            file=sys.stderr, dynamic_ncols=True)
            self._postfix()

    def _postfix(self) -> None:
        if self.bar is not None and self.finished:
            self.bar.set_postfix_str(f"reached {self.reached}/{self.finished} "
                                     f"({self.reached / self.finished:.0%})"
                                     + (f", failed {self.failed}" if self.failed else ""))

    def add(self, row: dict[str, Any]) -> None:
        self.finished += 1
        self.reached += row.get("status") == "reached"
        self.failed += row.get("status") == "error"
        if self.bar is not None:
            self.bar.update(1)
            self._postfix()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _in_process(study: Study, todo: Sequence[Job],
                finished: Callable[[Job, dict[str, Any], Trajectory | None], None]) -> None:
    for job in todo:
        finished(job, *run_job(study, job))


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise InputError("running jobs on Ray (--workers N > 1 or --address) needs Ray: "
                         "pip install '.[ray]' (or --workers 1 to run in this process)"
                         ) from None
    return ray


def _start_ray(workers: int, address: str | None) -> tuple[Any, bool, float]:
    ray = _import_ray()
    began = time.perf_counter()
    started = not ray.is_initialized()
    if started:
        options: dict[str, Any] = {"logging_level": "ERROR", "log_to_driver": False}
        if address is None:
            options.update(num_cpus=workers, include_dashboard=False)
        try:
            ray.init(address=address, **options)
        except (ConnectionError, ValueError, RuntimeError) as error:
            what = f"join the Ray cluster at {address}" if address else "start Ray"
            raise InputError(f"could not {what}: {error}") from None
    return ray, started, time.perf_counter() - began


def _on_ray(ray: Any, study: Study, todo: Sequence[Job], workers: int,
            finished: Callable[[Job, dict[str, Any], Trajectory | None], None],
            cancel: bool) -> None:
    """Run ``todo`` as Ray tasks, at most ``2 workers`` in flight; ``finished`` as each ends.

    On an interrupt the tasks still running are cancelled if ``cancel`` (a joined cluster);
    a local instance this study started is shut down instead (force-cancelling a task that
    is just completing can abort the driver: Ray's task manager check "Tried to complete task
    that was not pending", seen here under load).
    """
    task = ray.remote(num_cpus=1, max_retries=0)(run_job)
    study_ref = ray.put(study)
    queue = list(_order(todo))
    pending: dict[Any, Job] = {}
    try:
        while queue or pending:
            while queue and len(pending) < workers * 2:
                job = queue.pop(0)
                pending[task.remote(study_ref, job)] = job
            ready, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(ready[0])
            try:
                row, trajectory = ray.get(ready[0])
            except ray.exceptions.RayError as error:
                row, trajectory = _base_row(study, job), None
                row.update(status="error", error=f"{type(error).__name__}: {error}"[:2000],
                           job_seconds=None)
            finished(job, row, trajectory)
    finally:
        if cancel:
            for ref in pending:
                ray.cancel(ref, force=True)


def run_study(study: Study, out: str | pathlib.Path | None = None, workers: int = 1,
              address: str | None = None, resume: bool = True, quiet: bool = True,
              figures: bool = True) -> StudyResult:
    """Plan every job of ``study`` not yet in ``out``; write each as it finishes.

    ``out`` None keeps nothing on disk (no resume). ``workers``: jobs at once (1: in this
    process; more: a local Ray instance of that many CPUs, or at most that many tasks at once
    on the cluster at ``address``). ``resume`` false plans every job again. ``figures``:
    :func:`study_figures` into ``out/figures``, and ``figures/arena.png`` read back from
    ``benchmark.db`` (:func:`planners.studies.arena.plot_arena`). On Ctrl-C the result
    holds the finished jobs and ``interrupted``; the tables are written for them.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers must be an integer >= 1, got {workers!r}")
    began = time.perf_counter()
    folder = ResultsFolder(out, study, resume) if out is not None else None
    jobs = study.jobs()
    rows: dict[str, dict[str, Any]] = {}
    if folder is not None:
        for job in jobs:
            row = folder.done(job)
            if row is not None:
                rows[job.id] = row
    resumed = len(rows)
    todo = [job for job in jobs if job.id not in rows]
    progress = _Progress(len(jobs), list(rows.values()), quiet)

    def finished(job: Job, row: dict[str, Any], trajectory: Trajectory | None) -> None:
        if folder is not None:
            folder.record(job, row, trajectory)
        rows[job.id] = row
        progress.add(row)

    interrupted, startup, started, ray, concurrent = False, None, False, None, workers
    try:
        with stop_signals():  # SIGTERM and SIGHUP end the study as Ctrl-C does
            if len(todo) > 1 and (workers > 1 or address is not None):
                ray, started, startup = _start_ray(workers, address)
                if address is not None and workers == 1:  # the cluster's CPUs
                    concurrent = max(1, int(ray.cluster_resources().get("CPU", 1)))
                with stop_signals():  # again: ray.init sets handlers of its own
                    _on_ray(ray, study, todo, concurrent, finished, cancel=not started)
            else:
                _in_process(study, todo, finished)
    except KeyboardInterrupt:  # Ctrl-C, SIGTERM or SIGHUP (mm_fac.processes.Stopped)
        interrupted = True
    finally:
        progress.close()
        if started:
            with stop_signals():
                ray.shutdown()
    ordered = [rows[j.id] for j in jobs if j.id in rows]
    labels = [label for label in study.labels() if any(r["label"] == label for r in ordered)]
    summary_rows = table(ordered, labels) if ordered else []
    comparisons = compare_to_first(ordered, labels) if ordered else []
    result = StudyResult(study, ordered, summary_rows, comparisons, len(jobs), resumed,
                         sum(r.get("status") == "error" for r in ordered), interrupted,
                         time.perf_counter() - began, startup, concurrent)
    if folder is not None and ordered:
        result.files += folder.write_tables(ordered, result.as_dict(with_rows=False),
                                            format_study(result))
        database = write_benchmark_db(
            folder.folder / "benchmark.db", study, ordered,
            {r["job"]: solutions_of(folder.folder, r) for r in ordered})
        result.files.append(database)
        if figures:
            result.files += study_figures(result, folder.folder / "figures")
            from planners.studies.arena import plot_arena  # matplotlib only when drawing

            arena = folder.folder / "figures" / "arena.png"
            plot_arena(database, arena)
            result.files.append(arena)
    return result


def study_figures(result: StudyResult, folder: str | pathlib.Path) -> list[pathlib.Path]:
    """The figures of a study's rows (:mod:`planners.studies.figures`) as PNGs in ``folder``.

    ``reach_rate.png``, ``min_normalized_fac.png``, ``planning_seconds.png``; with two or
    more arm variants ``arm_variants.png``, with two or more metrics ``metrics_compared.png``.
    """
    from planners.studies import figures

    out = pathlib.Path(folder)
    rows = result.rows
    figures.plot_reach_rates(rows, out / "reach_rate.png")
    figures.plot_distribution(rows, "min_normalized_fac", "least normalised FAC along the plan",
                              out / "min_normalized_fac.png")
    figures.plot_distribution(rows, "planning_seconds", "planning time [s]",
                              out / "planning_seconds.png", log=True)
    files = [out / "reach_rate.png", out / "min_normalized_fac.png",
             out / "planning_seconds.png"]
    if len({r["arm"] for r in rows}) > 1:
        labels = dict(zip(result.study.arms, result.study.arm_labels, strict=True))
        figures.plot_arm_variants(rows, labels, out / "arm_variants.png")
        files.append(out / "arm_variants.png")
    if len({r["metric"] for r in rows}) > 1:
        figures.plot_metrics_compared(rows, out / "metrics_compared.png")
        files.append(out / "metrics_compared.png")
    return files


def format_study(result: StudyResult) -> str:
    """The readable table of a study's result (:func:`planners.studies.runner.run_study`)."""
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
    return format_rows(header, result.summary, result.rows, result.comparisons)
