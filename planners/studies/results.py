"""A study's results folder: one file pair per finished job, written as it finishes.

Layout of ``DIR``::

    study.json          the study's definition (Study.definition) and the version
    jobs/ID.json        a finished job's row (written last: its presence marks the job done)
    jobs/ID.npz         its trajectory (mm_fac.Trajectory; none for a failed job)
    rows.csv            one row per finished job (rows.parquet too when pyarrow is present)
    summary.json        the study table (planners.studies.table.table) and comparisons
    summary.txt         the same, readable
    benchmark.db        the rows as an OMPL benchmark database, for Planner Arena
                        (planners.studies.benchmark_db)
    figures/*.png       planners.studies.figures (planners.studies.runner.study_figures), and
                        figures/arena.png: Planner Arena's views read back from benchmark.db
                        (planners.studies.arena)

Every file is written atomically (:func:`mm_fac.files.atomic_open`), so a study killed at any
moment leaves finished jobs whole and no half-written file. A folder holding another study is
refused; a study that only draws more pairs than the folder's (same seed) extends it. A rerun
skips the finished jobs and plans the failed ones again.
"""

from __future__ import annotations

import csv
import io
import json
import math
import pathlib
from collections.abc import Sequence
from typing import Any

import mm_fac
from mm_fac.errors import InputError
from mm_fac.files import atomic_open, write_text_atomic
from mm_fac.trajectory import Trajectory
from planners.studies.definition import Job, Study

ROW_COLUMNS: tuple[str, ...] = (
    "job", "label", "terrain", "pair", "start_x", "start_y", "start_heading", "goal_x",
    "goal_y", "planner", "metric", "contact_model", "arm", "variant", "status", "stopped_by",
    "message", "steps", "path_length", "duration", "min_normalized_fac",
    "mean_normalized_fac", "min_tipover_margin", "min_ssm", "min_nesm", "min_tipping_energy",
    "min_N", "max_T_minus_rhoN",
    "final_state_stable", "fac_exact", "goal_stable_share", "why", "error",
    "planning_seconds", "first_path_seconds", "job_seconds", "trajectory")
"""Columns of ``rows.csv`` (and of a row dict), in order; SI units, headings in rad."""


class ResultsFolder:
    """The results folder of one study (see the module docstring)."""

    def __init__(self, folder: str | pathlib.Path, study: Study, resume: bool = True) -> None:
        """Open ``folder`` for ``study``; refuse a folder holding another study.

        ``resume`` false: the jobs already there are planned again (their files replaced).
        """
        self.folder = pathlib.Path(folder)
        self.study = study
        if self.folder.exists() and not self.folder.is_dir():
            raise InputError(f"--out {str(self.folder)!r} exists and is not a folder")
        self.jobs_dir = self.folder / "jobs"
        self._check_match(resume)
        self.jobs_dir.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.folder / "study.json", json.dumps(
            {"definition": study.definition(), "source": study.source,
             "mm_fac_version": mm_fac.__version__}, indent=2) + "\n")
        self.resume = resume

    def _check_match(self, resume: bool) -> None:
        marker = self.folder / "study.json"
        if not marker.is_file():
            if self.folder.is_dir() and any(self.folder.iterdir()):
                raise InputError(f"--out {str(self.folder)!r} is not empty and holds no study "
                                 "(no study.json); choose an empty or new folder")
            return
        try:
            theirs = json.loads(marker.read_text())["definition"]
        except (ValueError, KeyError) as error:
            raise InputError(f"{marker} is not a study file ({error}); choose another --out"
                             ) from None
        ours = self.study.definition()
        differs = sorted(k for k in set(ours) | set(theirs)
                         if k not in ("pairs", "pair_draw") and ours.get(k) != theirs.get(k))
        if not differs:
            differs += _pair_difference(ours, theirs)
        if differs:
            raise InputError(f"--out {str(self.folder)!r} holds another study (it differs in "
                             f"{', '.join(differs)}); give another --out, or the same study to "
                             "resume it")

    def path(self, job: Job, suffix: str) -> pathlib.Path:
        """``jobs/ID.json`` or ``jobs/ID.npz``."""
        return self.jobs_dir / f"{job.id}{suffix}"

    def done(self, job: Job) -> dict[str, Any] | None:
        """The row of a finished job; None if it has not finished, failed, or ``resume`` is off.

        A failed job (status ``error``: its error may have been the machine's) is planned again.
        """
        if not self.resume:
            return None
        row_file = self.path(job, ".json")
        if not row_file.is_file():
            return None
        try:
            row = json.loads(row_file.read_text())
        except ValueError:
            return None  # cannot happen with atomic writes; planned again if it does
        if row.get("status") == "error" or not self.path(job, ".npz").is_file():
            return None
        return row

    def record(self, job: Job, row: dict[str, Any], trajectory: Trajectory | None) -> None:
        """Write a finished job: its trajectory first, then its row (the job's 'done' mark)."""
        if trajectory is not None:
            trajectory.save(self.path(job, ".npz"), overwrite=True)
            row["trajectory"] = str(pathlib.Path("jobs") / f"{job.id}.npz")
        write_text_atomic(self.path(job, ".json"), json.dumps(row, indent=1) + "\n")

    def write_tables(self, rows: Sequence[dict[str, Any]], summary: dict[str, Any],
                     summary_text: str) -> list[pathlib.Path]:
        """``rows.csv`` (+ ``rows.parquet`` with pyarrow), ``summary.json``, ``summary.txt``."""
        written = [write_text_atomic(self.folder / "rows.csv", rows_csv(rows)),
                   write_text_atomic(self.folder / "summary.json",
                                     json.dumps(summary, indent=2) + "\n"),
                   write_text_atomic(self.folder / "summary.txt", summary_text + "\n")]
        parquet = write_parquet(rows, self.folder / "rows.parquet")
        if parquet is not None:
            written.append(parquet)
        return written


def _pair_difference(ours: dict[str, Any], theirs: dict[str, Any]) -> list[str]:
    """[] when ``ours`` draws the folder's pairs or more of them (the same seed), else why."""
    if ours["pair_draw"] is None or theirs.get("pair_draw") is None:
        return [] if ours["pairs"] == theirs.get("pairs") else ["pairs"]
    mine, old = dict(ours["pair_draw"]), dict(theirs["pair_draw"])
    if mine.pop("count") < old.pop("count") or mine != old:
        return ["pairs"]
    return []


def _flat(value: Any) -> Any:
    if isinstance(value, dict | list):
        return json.dumps(value)
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    return "" if value is None else value


def rows_csv(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV text with :data:`ROW_COLUMNS` (empty cell: missing, None or NaN)."""
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=ROW_COLUMNS, extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _flat(row.get(k)) for k in ROW_COLUMNS})
    return stream.getvalue()


def write_parquet(rows: Sequence[dict[str, Any]], path: pathlib.Path) -> pathlib.Path | None:
    """``rows`` as a Parquet file when pyarrow is installed (else nothing, None)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    columns = {k: [None if v == "" else v for v in (_flat(r.get(k)) for r in rows)]
               for k in ROW_COLUMNS}
    table = pa.table(columns)
    with atomic_open(path, "wb") as stream:
        pq.write_table(table, stream)
    return path
