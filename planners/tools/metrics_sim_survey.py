"""A study's plans executed in MuJoCo, per metric: ``python -m planners.tools.metrics_sim_survey``.

``DIR [--planners greedy,search] [--workers N] [--out FILE.json] [--from FILE.json] [--json]``.
``DIR`` is a study's results folder (e.g. ``mm-fac study metrics_compared --out DIR``);
``--from`` summarises the simulations an earlier ``--out`` kept instead of running them again.

The independent check of the ``metrics_compared`` study: its rows say how each node metric
(FAC, the force angle, SSM, NESM, tipping energy, distance) fared in the planner's own contact
model; here every job's trajectory (whatever its plan status: a partial path is executed as
far as it was planned) runs in the simulator (:func:`mm_fac.simulate`, default
:class:`~mm_fac.sim.SimSettings`, the trajectory's own robot, terrain and friction), which
shares no equations with the planner's contact model.

Per job: the simulated status (``completed``, ``tipped``, ``lost_contact``, ``diverged``),
lift-off seconds summed over the wheels [s] (a wheel's filtered normal force below 2 % of an
equal share of the weight), the least normal force [N], the largest friction use
``|F_t| / (rho N)``, the largest tracking error [m]. Per (terrain, label) and per label over
the terrains: jobs, completed, tipped, median lift-off [s], the share of jobs that lifted a
wheel for more than 0.1 s, and lift-off seconds per planned second (plans that stop early
have less time to lift off in). The same over the plans that reached the goal only. And the
cross-check of FAC itself: among the plans with a state of FAC 0 against those with FAC > 0
throughout (all plans, and reached plans only), the share that lifted a wheel for more than
0.1 s, tipped or lost contact.

Slow (about 4 s of simulation per 10 s trajectory on this machine); ``--workers`` processes
share the jobs. Not a test.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import pathlib
import statistics
import sys
from collections.abc import Sequence
from typing import Any

LIFT_OFF_SECONDS = 0.1
"""A job 'lifted a wheel' when its lift-off, summed over the wheels, exceeds this [s]."""


def simulate_job(row: dict[str, Any], folder: str) -> dict[str, Any]:
    """One job's trajectory in MuJoCo: the row's keys and the simulation's summary."""
    import mm_fac
    from mm_fac.trajectory import Trajectory

    trajectory = Trajectory.load(pathlib.Path(folder) / row["trajectory"])
    result = mm_fac.simulate(trajectory, contact_models=())
    summary = result.summary
    return {"job": row["job"], "terrain": row["terrain"], "label": row["label"],
            "planner": row["planner"], "metric": row["metric"], "plan_status": row["status"],
            "min_normalized_fac": row["min_normalized_fac"], "duration": row["duration"],
            "sim_status": result.status,
            "lift_off_seconds": float(sum(summary["lift_off_seconds"])),
            "min_normal": float(min(summary["min_normal"])),
            "max_friction_use": float(summary["max_friction_use"]),
            "max_tracking_error": float(summary["max_tracking_error"])}


def study_rows(folder: pathlib.Path, planners: Sequence[str] | None) -> list[dict[str, Any]]:
    """The study's rows with a trajectory (``jobs/ID.json``), optionally of some planners only."""
    rows = [json.loads(path.read_text()) for path in sorted((folder / "jobs").glob("*.json"))]
    return [row for row in rows if row.get("trajectory")
            and (not planners or row["planner"] in planners)]


def _group(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    lift = [r["lift_off_seconds"] for r in results]
    planned = sum(r["duration"] or 0.0 for r in results)
    return {"jobs": len(results),
            "lift_off_per_planned_second": sum(lift) / planned if planned else None,
            "completed": sum(r["sim_status"] == "completed" for r in results),
            "tipped": sum(r["sim_status"] == "tipped" for r in results),
            "lost_contact": sum(r["sim_status"] == "lost_contact" for r in results),
            "median_lift_off_seconds": statistics.median(lift) if lift else None,
            "share_lifting_a_wheel": (sum(v > LIFT_OFF_SECONDS for v in lift) / len(lift)
                                      if lift else None)}


def summarise(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per (terrain, label), per label, and FAC 0 against FAC > 0 plans."""
    labels = list(dict.fromkeys(r["label"] for r in results))
    terrains = list(dict.fromkeys(r["terrain"] for r in results))
    per_terrain = [{"terrain": t, "label": label, **_group(mine)} for t in terrains
                   for label in labels
                   if (mine := [r for r in results if r["terrain"] == t and r["label"] == label])]
    per_label = [{"label": label, **_group([r for r in results if r["label"] == label])}
                 for label in labels]
    reached = [r for r in results if r["plan_status"] == "reached"]
    per_label_reached = [{"label": label, **_group([r for r in reached if r["label"] == label])}
                         for label in labels if any(r["label"] == label for r in reached)]

    def trouble(r: dict[str, Any]) -> bool:
        return r["lift_off_seconds"] > LIFT_OFF_SECONDS or r["sim_status"] in ("tipped",
                                                                              "lost_contact")

    split = {}
    for among, plans in (("", results), ("reached_", reached)):
        for name, mine in (("fac_zero", [r for r in plans if r["min_normalized_fac"] == 0]),
                           ("fac_positive", [r for r in plans
                                             if (r["min_normalized_fac"] or 0) > 0])):
            bad = sum(map(trouble, mine))
            split[among + name] = {"plans": len(mine), "in_trouble": bad,
                                   "share_in_trouble": bad / len(mine) if mine else None}
    return {"per_terrain": per_terrain, "per_label": per_label,
            "per_label_reached": per_label_reached, "fac_zero_vs_positive": split}


def main(argv: Sequence[str] | None = None) -> int:
    """Simulate the study's trajectories; print the tables (or one JSON object)."""
    parser = argparse.ArgumentParser(prog="python -m planners.tools.metrics_sim_survey",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("folder", metavar="DIR", help="a study's results folder")
    parser.add_argument("--planners", help="comma-separated planners to simulate (default all)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--out", help="write every job's row and the summary to this .json")
    parser.add_argument("--from", dest="source", help="summarise the simulations of an earlier "
                        "--out FILE.json instead of running them")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    folder = pathlib.Path(args.folder)
    if not (folder / "study.json").is_file():
        parser.exit(2, f"{parser.prog}: error: {folder} holds no study (no study.json)\n")
    rows = study_rows(folder, args.planners.split(",") if args.planners else None)
    results: list[dict[str, Any]] = []
    failed: list[dict[str, str]] = []
    if args.source:
        kept = {r["job"]: r for r in json.loads(pathlib.Path(args.source).read_text())["jobs"]}
        by_job = {row["job"]: row for row in rows}
        results = [dict(kept[job], duration=by_job[job]["duration"]) for job in by_job
                   if job in kept]
        rows = []
    with concurrent.futures.ProcessPoolExecutor(max(1, args.workers)) as pool:
        futures = [pool.submit(simulate_job, row, str(folder)) for row in rows]
        for k, future in enumerate(concurrent.futures.as_completed(futures), 1):
            row = rows[futures.index(future)]
            try:
                results.append(future.result())
            except Exception as error:  # noqa: BLE001 - one failed simulation, the rest go on
                failed.append({"job": row["job"], "error": f"{type(error).__name__}: {error}"})
                print(f"[{k}/{len(rows)}] {row['job']}: failed: {failed[-1]['error']}",
                      file=sys.stderr)
                continue
            print(f"[{k}/{len(rows)}] {results[-1]['job']}: {results[-1]['sim_status']}, "
                  f"lift-off {results[-1]['lift_off_seconds']:.2f} s", file=sys.stderr)
    order = {row["job"]: k for k, row in enumerate(rows)}
    results.sort(key=lambda r: order.get(r["job"], -1))
    report = {"study": str(folder), "jobs": results, "failed": failed, **summarise(results)}
    if args.out:
        pathlib.Path(args.out).write_text(json.dumps(report, indent=1) + "\n")
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"{'terrain / label':<52}{'jobs':>5}{'done':>6}{'tipped':>7}{'lost':>5}"
          f"{'lift s':>8}{'lifting':>8}{'lift/s':>8}")
    for entry in (report["per_terrain"] + [dict(e, terrain="all") for e in report["per_label"]]
                  + [dict(e, terrain="reached") for e in report["per_label_reached"]]):
        median, rate = entry["median_lift_off_seconds"], entry["lift_off_per_planned_second"]
        print(f"{entry['terrain'] + ' | ' + entry['label']:<52}{entry['jobs']:>5}"
              f"{entry['completed']:>6}{entry['tipped']:>7}{entry['lost_contact']:>5}"
              f"{'-' if median is None else format(median, '.2f'):>8}"
              f"{entry['share_lifting_a_wheel']:>8.0%}"
              f"{'-' if rate is None else format(rate, '.3f'):>8}")
    for name, entry in report["fac_zero_vs_positive"].items():
        share = entry["share_in_trouble"]
        print(f"{name.replace('reached_', 'reached ').replace('_', ' ')} plans: "
              f"{entry['plans']}, lifted a wheel > "
              f"{LIFT_OFF_SECONDS} s, tipped or lost contact: {entry['in_trouble']}"
              + ("" if share is None else f" ({share:.0%})"))
    for entry in failed:
        print(f"failed: {entry['job']}: {entry['error']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
