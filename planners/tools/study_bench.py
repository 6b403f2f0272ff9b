"""Measure a study on this machine: one process against Ray workers, and a kill then resume.

``python -m planners.tools.study_bench [--pairs 20] [--workers 2] [--max-expansions 60] [--kill]
[--out DIR] [--json]`` writes a study of ``pairs`` plans (the search with the free arm on seeded
pairs of the demo's scenario, ``mobile_manipulator``: the study ``locked_arms`` without its
locked arms; each plan stops at its first path or its expansions, so the plans repeat exactly)
into ``DIR/study.toml`` and runs it, in one process one after the other:

1. with ``--workers 1`` (in this process, no Ray) into ``DIR/one``;
2. with ``--workers N`` (a local Ray instance) into ``DIR/ray``: the wall-clock time with and
   without Ray's start-up, the speed-up against 1, and whether the rows are the same
   (:data:`planners.studies.definition.TIMING_COLUMNS` aside);
3. with ``--kill``: ``mm-fac study`` on Ray in a child process, killed (SIGKILL) when half the
   jobs are written, then resumed (the same study, on Ray): the jobs it found, Ray processes
   left running after the kill, and whether the rows equal step 1's.

Timings are of this machine at this moment: run nothing else meanwhile. Not a test.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from typing import Any

from mm_fac.errors import MmFacError
from planners.studies.definition import TIMING_COLUMNS, load_study
from planners.studies.runner import run_study

STUDY = """name = "bench"
scenario = "mobile_manipulator"
planners = ["search"]
arms = ["free"]
max_expansions = {budget}
time_limit = 900.0
[pairs]
count = {pairs}
seed = {seed}
"""


def _plans(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def _ray_processes() -> int:
    found = subprocess.run(["pgrep", "-fc", "raylet|gcs_server|ray::"], capture_output=True,
                           text=True, check=False)
    return int(found.stdout.strip() or 0)


def _kill_and_resume(study_file: pathlib.Path, out: pathlib.Path, workers: int, jobs: int
                     ) -> dict[str, Any]:
    command = [sys.executable, "-c", "import sys; from planners.cli import main; sys.exit(main())",
               "study", str(study_file), "--out", str(out), "--workers", str(workers),
               "--quiet", "--no-figures"]
    began = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    while len(list((out / "jobs").glob("*.json"))) < jobs // 2:
        if child.poll() is not None:
            raise SystemExit(f"the study ended (exit {child.returncode}) before half its jobs")
        time.sleep(0.1)
    child.send_signal(signal.SIGKILL)
    child.wait()
    killed_after = time.perf_counter() - began
    time.sleep(5.0)  # Ray's processes notice their driver is gone
    left = _ray_processes()
    done = len(list((out / "jobs").glob("*.json")))
    resumed = run_study(load_study(study_file), out, workers, figures=False)
    return {"killed_after_seconds": killed_after, "jobs_done_at_kill": done,
            "ray_processes_left_5s_after_kill": left, "resumed": resumed.resumed,
            "rerun_seconds": resumed.seconds, "rows": resumed.rows}


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry (see the module docstring)."""
    from planners.cli.options import Parser, add_json, check_out_folder, int_at_least

    parser = Parser(prog="python -m planners.tools.study_bench",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--pairs", type=int_at_least("--pairs", 1), default=20,
                        help="pairs, one plan each (default: 20)")
    parser.add_argument("--pairs-seed", type=int_at_least("--pairs-seed", 0), default=0,
                        help="seed of the pairs' draw (default: 0)")
    parser.add_argument("--max-expansions", type=int_at_least("--max-expansions", 1),
                        default=60, help="per plan: the search's expansions (default: 60)")
    parser.add_argument("--workers", type=int_at_least("--workers", 1), default=2,
                        help="Ray workers (default: 2)")
    parser.add_argument("--kill", action="store_true", help="also kill a study and resume it")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="results folder (default: a temporary one); an existing one is "
                             "refused without --overwrite")
    parser.add_argument("--overwrite", action="store_true", help="replace what --out holds")
    add_json(parser)
    args = parser.parse_args(argv)
    if args.out is not None:
        try:
            check_out_folder(args.out, args.overwrite)
        except MmFacError as error:
            parser.error(str(error))
    out = pathlib.Path(args.out or tempfile.mkdtemp(prefix="mm-fac-study-bench-"))
    for sub in ("one", "ray", "killed"):
        shutil.rmtree(out / sub, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)
    study_file = out / "study.toml"
    study_file.write_text(STUDY.format(budget=args.max_expansions, pairs=args.pairs,
                                       seed=args.pairs_seed))
    study = load_study(study_file)
    one = run_study(study, out / "one", 1, figures=False)
    ray = run_study(study, out / "ray", args.workers, figures=False)
    startup = ray.ray_startup_seconds or 0.0
    report: dict[str, Any] = {
        "plans": one.jobs, "cpus": os.cpu_count(), "workers": args.workers,
        "one_process_seconds": one.seconds, "ray_seconds": ray.seconds,
        "ray_startup_seconds": startup, "speedup": one.seconds / ray.seconds,
        "speedup_without_startup": one.seconds / (ray.seconds - startup),
        "rows_identical": _plans(one.rows) == _plans(ray.rows),
        "reached": sum(r["status"] == "reached" for r in one.rows),
        "job_seconds_one_process": sorted(round(r["job_seconds"], 2) for r in one.rows),
    }
    if args.kill:
        killed = _kill_and_resume(study_file, out / "killed", args.workers, one.jobs)
        rows = killed.pop("rows")
        report["kill"] = dict(killed, rows_identical=_plans(rows) == _plans(one.rows))
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"{report['plans']} plans ({report['reached']} reached), {report['cpus']} CPUs, "
          f"results in {out}")
    print(f"  1 process:         {one.seconds:7.1f} s")
    print(f"  Ray, {args.workers} workers:    {ray.seconds:7.1f} s (start-up {startup:.1f} s): "
          f"speed-up {report['speedup']:.2f}x, {report['speedup_without_startup']:.2f}x "
          "without the start-up")
    print(f"  rows identical (timings aside): {report['rows_identical']}")
    if args.kill:
        k = report["kill"]
        print(f"  killed after {k['killed_after_seconds']:.1f} s with {k['jobs_done_at_kill']} "
              f"jobs written; {k['ray_processes_left_5s_after_kill']} Ray processes left 5 s "
              f"later; the rerun found {k['resumed']}, finished in {k['rerun_seconds']:.1f} s; "
              f"rows identical to 1 process: {k['rows_identical']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
