"""The paper's claim in the simulator: ``python -m planners.tools.sim_paper_claim [--json]``.

Singh & Krishna (2015) claim that planning with the FAC metric keeps the robot stable where
distance-only planning does not. This tool checks that claim in MuJoCo rather than in the
planner's own contact model:

1. **Plan** each of the paper's scenarios (``--scenarios``, default :data:`SCENARIOS`: the four
   base pairs and the two mobile-manipulator ones) with each metric (``--metrics``, default
   ``fac,distance,tipover``), exactly as ``mm-fac compare`` does
   (:func:`planners.experiments.runs.run_plan`): the scenario's settings with only its
   ``planner`` set to ``--planner`` (default ``greedy``, the paper's incremental planner; or
   ``search``), the base alone for ``paper_base_*``, the free arm from the first arm start
   (``X_m0``) for the mobile manipulator. Each plan is bounded as in the comparison: the
   greedy planner by the scenario's ``max_steps`` (200 steps of 0.2 s), the search by the
   scenario's ``time_limit`` (10 s base, 60 s mobile manipulator with ``first_solution``);
   ``--max-steps``, ``--time-limit`` and ``--max-expansions`` override them.
2. **Execute** the planned trajectory, whatever its plan status (a ``no_feasible_control``
   path is executed as far as it was planned), with :func:`mm_fac.simulate` and its default
   :class:`~mm_fac.sim.SimSettings` (the contact's friction ``rho``).
3. **Report** one row per (scenario, metric), :data:`ROW_KEYS`: plan status, path length [m],
   duration [s], least normalised FAC along the plan (the planner's), the simulated status
   (:data:`mm_fac.sim.result.STATUSES`) and duration [s], lift-off seconds summed over the
   wheels and of the worst wheel [s] (a wheel has lifted off while its filtered normal force is
   below 2 % of an equal share of the weight), the least filtered normal force over wheels and
   time [N], the largest friction use ``|F_t| / (rho N)``, sliding seconds summed over the
   wheels [s], the largest tracking error [m], and the wall-clock seconds of the plan and of
   the simulation [s] (the first plan of a process includes numba's compilation unless its
   cache is warm).
4. **Answer** "does FAC planning keep the wheels down where distance-only planning does not?"
   (:func:`verdict`): per scenario, FAC against distance (and against tip-over): which path
   lifted its wheels off for less time, over the whole simulations, per second of them, and
   over the common window (the first seconds both simulations recorded: a distance path that
   stopped early with ``no_feasible_control``, or a simulation that ended in ``lost_contact``,
   has less time to lift off in); which had the higher least normal force; which completed in
   simulation; and the counts over the scenarios, printed whatever they show.

``--static-sag`` and ``--suspension-travel`` soften the simulated suspension
(:class:`~mm_fac.sim.SimSettings`; default 0.01 m and 0.08 m): the planner's rigid chassis
stands on all its wheels whatever the ground's twist (its contact gaps, up to about 6 cm on
these paths, are ignored by every contact model), while a stiff spring per wheel lets a wheel
over a dip hang, so the default simulation's lift-off is largely the terrain's twist.

``--out DIR`` keeps ``rows.json``, ``rows.csv``, and each job's trajectory (``SCENARIO__METRIC
.npz``) and simulation (``SCENARIO__METRIC.sim.npz``). Progress, one line per job, goes to
stderr. Timings are of this machine at this moment. Not a test: the numbers the paper-claim
issue quotes.
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, Final

import numpy as np

import mm_fac
import planners
from mm_fac.conventions import GRAVITY
from mm_fac.files import write_text_atomic
from mm_fac.robot.model import load_robot
from mm_fac.sim.result import STATUSES
from mm_fac.trajectory import Trajectory
from planners.experiments.runs import run_plan
from planners.experiments.scenario import Scenario

SCENARIOS: Final[tuple[str, ...]] = (
    "paper_base_1", "paper_base_2", "paper_base_3", "paper_base_4",
    "paper_mobile_manipulator", "paper_mobile_manipulator_2")
"""The paper's shipped scenarios (``mm-fac compare --scenario NAME``)."""

METRICS: Final[tuple[str, ...]] = ("fac", "distance", "tipover")
"""The node metrics the paper compares."""

ROW_KEYS: Final[tuple[str, ...]] = (
    "scenario", "metric", "planner", "variant", "plan_status", "steps", "path_length",
    "duration", "min_normalized_fac", "sim_status", "sim_message", "sim_steps", "sim_duration",
    "wheels", "lift_off_seconds", "lift_off_seconds_worst", "lift_off_share", "wheels_lifted",
    "min_normal", "max_friction_use", "slide_seconds", "max_tracking_error", "plan_seconds",
    "sim_seconds")
"""The keys of a row of :func:`run_case`, in table order. Units: path_length, max_tracking_error
[m]; duration, sim_duration, lift_off_seconds (sum over wheels), lift_off_seconds_worst (the
worst wheel), slide_seconds (sum over wheels), plan_seconds, sim_seconds [s]; min_normal [N];
min_normalized_fac, lift_off_share (lift-off seconds / (sim_duration * wheels)),
max_friction_use (|F_t| / (rho N)) dimensionless; wheels_lifted: how many wheels lifted off at
all; sim_steps: the steps recorded (0: the simulation ended before the trajectory began, e.g.
in its settling, and its numbers are zeros, not a clean run)."""

NORMAL_TIE: Final[float] = 0.01
"""Least normal forces closer than this [N] are equal in :func:`verdict` (both 0 when both
paths lift a wheel off)."""


def scenario_for(name: str, planner: str = "greedy", max_steps: int | None = None,
                 time_limit: float | None = None, max_expansions: int | None = None
                 ) -> Scenario:
    """The shipped scenario ``name`` with its planner set to ``planner`` and its bounds changed.

    ``max_steps`` (steps of ``dt``), ``time_limit`` [s] and ``max_expansions`` (nodes) left
    ``None`` keep the scenario's.
    """
    changes: dict[str, Any] = {"planner": planner}
    for key, value in (("max_steps", max_steps), ("time_limit", time_limit),
                       ("max_expansions", max_expansions)):
        if value is not None:
            changes[key] = value
    return planners.load_scenario(name).with_planner(**changes)


def run_case(name: str, metric: str, planner: str = "greedy", max_steps: int | None = None,
             time_limit: float | None = None, max_expansions: int | None = None,
             settings: mm_fac.SimSettings | None = None
             ) -> tuple[dict[str, Any], Trajectory, mm_fac.SimResult]:
    """Plan scenario ``name`` with ``metric`` as ``mm-fac compare`` does, then simulate it.

    Returns the row (:data:`ROW_KEYS`), the planned trajectory and the simulation. The arm is
    the scenario's free arm from its first arm start (the base alone for a base scenario).
    ``settings`` default: :class:`~mm_fac.SimSettings` with the scenario's friction ``rho``.
    """
    scenario = scenario_for(name, planner, max_steps, time_limit, max_expansions)
    if settings is not None:
        settings = replace(settings, rho=scenario.planner.contact.rho)
    began = time.perf_counter()
    trajectory = run_plan(scenario, metric, "free", quiet=True)
    plan_seconds = time.perf_counter() - began
    began = time.perf_counter()
    result = mm_fac.simulate(trajectory, settings=settings)
    sim_seconds = time.perf_counter() - began
    return row_of(name, trajectory, result, plan_seconds, sim_seconds), trajectory, result


def lift_off_so_far(result: mm_fac.SimResult, total_mass: float) -> np.ndarray:
    """(S,) lift-off seconds summed over the wheels from the start to each recorded step [s].

    A wheel has lifted off while its filtered normal force is below the simulation's
    ``lift_off_fraction`` of an equal share of the weight of ``total_mass`` [kg] (the
    simulator's rule: the last value is the sum of ``summary["lift_off_seconds"]``).
    """
    settings = result.metadata["settings"]
    n = len(result.wheel_names)
    threshold = settings["lift_off_fraction"] * total_mass * -GRAVITY[2] / n
    lifted = np.count_nonzero(~(result.normal > threshold), axis=1)
    return np.cumsum(lifted) * settings["timestep"]


def row_of(name: str, trajectory: Trajectory, result: mm_fac.SimResult, plan_seconds: float,
           sim_seconds: float) -> dict[str, Any]:
    """One row (:data:`ROW_KEYS`) from a plan and its simulation."""
    summary = result.summary
    lift = [float(s) for s in summary["lift_off_seconds"]]
    wheels = len(lift)
    sim_duration = float(summary["duration"])
    meta = trajectory.metadata
    row = {
        "scenario": name, "metric": meta.get("metric"), "planner": meta.get("planner"),
        "variant": meta.get("variant"), "plan_status": trajectory.status,
        "steps": trajectory.n_steps, "path_length": float(trajectory.path_length),
        "duration": float(trajectory.duration),
        "min_normalized_fac": float(trajectory.normalized_fac.min()),
        "sim_status": result.status, "sim_message": result.message,
        "sim_steps": len(result.t), "sim_duration": sim_duration, "wheels": wheels,
        "lift_off_seconds": sum(lift), "lift_off_seconds_worst": max(lift, default=0.0),
        "lift_off_share": sum(lift) / (sim_duration * wheels) if sim_duration > 0 and wheels
        else 0.0,
        "wheels_lifted": sum(s > 0 for s in lift),
        "min_normal": float(min(summary["min_normal"], default=math.nan)),
        "max_friction_use": float(summary["max_friction_use"]),
        "slide_seconds": float(sum(summary["slide_seconds"])),
        "max_tracking_error": float(summary["max_tracking_error"]),
        "plan_seconds": plan_seconds, "sim_seconds": sim_seconds}
    return {key: row[key] for key in ROW_KEYS}


def run_all(scenarios: Sequence[str] = SCENARIOS, metrics: Sequence[str] = METRICS,
            planner: str = "greedy", max_steps: int | None = None,
            time_limit: float | None = None, max_expansions: int | None = None,
            settings: mm_fac.SimSettings | None = None, out: pathlib.Path | None = None,
            report: Callable[[str], None] | None = None
            ) -> tuple[list[dict[str, Any]], dict[tuple[str, str], np.ndarray]]:
    """:func:`run_case` for every (scenario, metric); ``report`` gets a line per job.

    Returns the rows and, per (scenario, metric), :func:`lift_off_so_far` (what
    :func:`verdict` compares over a common window). With ``out``, each job's trajectory and
    simulation are written there (replacing them).
    """
    rows = []
    profiles: dict[tuple[str, str], np.ndarray] = {}
    jobs = [(s, m) for s in scenarios for m in metrics]
    for k, (name, metric) in enumerate(jobs, 1):
        if report is not None:
            report(f"[{k}/{len(jobs)}] {name} {metric}: planning ({planner}) ...")
        row, trajectory, result = run_case(name, metric, planner, max_steps, time_limit,
                                           max_expansions, settings)
        scenario = planners.load_scenario(name)
        mass = load_robot(scenario.robot_name, with_arm=scenario.with_arm,
                          visuals=False).total_mass
        profiles[(name, metric)] = lift_off_so_far(result, mass)
        if out is not None:
            trajectory.save(out / f"{name}__{metric}.npz", overwrite=True)
            result.save(out / f"{name}__{metric}.sim.npz", overwrite=True)
        if report is not None:
            report(f"[{k}/{len(jobs)}] {name} {metric}: plan {row['plan_status']} "
                   f"({row['plan_seconds']:.1f} s), sim {row['sim_status']} at "
                   f"{row['sim_duration']:.1f} s ({row['sim_seconds']:.1f} s), lift-off "
                   f"{row['lift_off_seconds']:.2f} s, least N {row['min_normal']:.2f} N")
        rows.append(row)
    return rows, profiles


def _better(a: float, b: float, tie: float) -> bool | None:
    """``a < b`` (None: within ``tie`` of each other)."""
    return None if abs(a - b) <= tie else a < b


def verdict(rows: Sequence[dict[str, Any]], against: str = "distance",
            profiles: dict[tuple[str, str], np.ndarray] | None = None) -> dict[str, Any]:
    """FAC against ``against`` per scenario, and the counts (module docstring, 4).

    Per scenario holding both, each comparison ``True`` (FAC better), ``None`` (a tie) or
    ``False``:

    - ``less_lift_off``: the FAC path's lift-off seconds summed over the wheels are smaller
      (whole simulations: a simulation that ended early, or a path that stopped early, had
      less time to lift off in);
    - ``less_lift_off_share``: the same per second of simulation and wheel;
    - ``less_lift_off_common``: the same over the common window, the first ``common_window``
      seconds both simulations recorded (needs ``profiles``, :func:`run_all`);
    - ``higher_min_normal``: the least filtered normal force [N] is higher (ties within
      :data:`NORMAL_TIE`, e.g. both 0);
    - ``completed``: FAC's simulation completed and the other's did not (None: both or
      neither).

    The counts: per comparison how many scenarios FAC won, tied and lost; how many
    simulations of each completed, and completed without any lift-off.
    """
    by = {(r["scenario"], r["metric"]): r for r in rows}
    per = []
    for name in dict.fromkeys(r["scenario"] for r in rows):
        fac, other = by.get((name, "fac")), by.get((name, against))
        if fac is None or other is None:
            continue
        entry: dict[str, Any] = {"scenario": name}
        for key in ("plan_status", "sim_status", "sim_duration", "lift_off_seconds",
                    "lift_off_share", "min_normal"):
            entry[f"fac_{key}"], entry[f"other_{key}"] = fac[key], other[key]
        entry["less_lift_off"] = _better(fac["lift_off_seconds"], other["lift_off_seconds"],
                                         1e-9)
        entry["less_lift_off_share"] = _better(fac["lift_off_share"], other["lift_off_share"],
                                               1e-9)
        higher = _better(other["min_normal"], fac["min_normal"], NORMAL_TIE)
        entry["higher_min_normal"] = higher
        done = (fac["sim_status"] == "completed", other["sim_status"] == "completed")
        entry["completed"] = None if done[0] == done[1] else done[0]
        a = None if profiles is None else profiles.get((name, "fac"))
        b = None if profiles is None else profiles.get((name, against))
        if a is not None and b is not None and len(a) and len(b):
            k = min(len(a), len(b))
            entry["common_window"] = min(fac["sim_duration"], other["sim_duration"])
            entry["fac_lift_off_common"], entry["other_lift_off_common"] = (float(a[k - 1]),
                                                                            float(b[k - 1]))
            entry["less_lift_off_common"] = _better(float(a[k - 1]), float(b[k - 1]), 1e-9)
        else:
            entry["common_window"] = entry["fac_lift_off_common"] = None
            entry["other_lift_off_common"] = entry["less_lift_off_common"] = None
        per.append(entry)
    counts = {}
    for key in ("less_lift_off", "less_lift_off_share", "less_lift_off_common",
                "higher_min_normal", "completed"):
        counts[key] = {"fac_better": sum(p[key] is True for p in per),
                       "tie": sum(p[key] is None for p in per),
                       "fac_worse": sum(p[key] is False for p in per)}
    for who in ("fac", "other"):
        counts[f"{who}_completed"] = sum(p[f"{who}_sim_status"] == "completed" for p in per)
        counts[f"{who}_completed_no_lift_off"] = sum(
            p[f"{who}_sim_status"] == "completed" and p[f"{who}_lift_off_seconds"] == 0
            for p in per)
    return {"against": against, "scenarios": len(per), "counts": counts, "per_scenario": per}


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a fixed-width table (units in the header)."""
    head = (f"{'scenario':<27}{'metric':<9}{'plan':<20}{'len m':>7}{'dur s':>7}{'FACmin':>7}"
            f"  {'sim':<13}{'sim s':>6}{'lift s':>7}{'worst':>6}{'share':>6}{'N min':>7}"
            f"{'fric':>6}{'slide s':>8}{'track m':>8}{'plan s':>7}{'sim s':>6}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['scenario']:<27}{r['metric']:<9}{r['plan_status']:<20}{r['path_length']:>7.2f}"
            f"{r['duration']:>7.1f}{r['min_normalized_fac']:>7.3f}  "
            f"{r['sim_status'] + ('!' if r['sim_steps'] == 0 else ''):<13}"
            f"{r['sim_duration']:>6.1f}{r['lift_off_seconds']:>7.2f}"
            f"{r['lift_off_seconds_worst']:>6.2f}{r['lift_off_share']:>6.2f}"
            f"{r['min_normal']:>7.2f}{r['max_friction_use']:>6.2f}{r['slide_seconds']:>8.2f}"
            f"{r['max_tracking_error']:>8.2f}{r['plan_seconds']:>7.1f}{r['sim_seconds']:>6.1f}")
    return "\n".join(lines)


def format_verdict(answer: dict[str, Any]) -> str:
    """The answer to the claim, in a few lines."""
    other = answer["against"]
    word = {True: "fac", None: "tie", False: other}
    lines = [f"FAC against {other} ({answer['scenarios']} scenarios); lift-off [s] fac vs "
             f"{other}: whole runs, over the common window; least N [N]; sim statuses "
             "(at sim second); better:"]
    for p in answer["per_scenario"]:
        common = ("-" if p["common_window"] is None else
                  f"{p['fac_lift_off_common']:.2f} vs {p['other_lift_off_common']:.2f} in "
                  f"{p['common_window']:.1f} s")
        lines.append(
            f"  {p['scenario']:<27}{p['fac_lift_off_seconds']:6.2f} vs "
            f"{p['other_lift_off_seconds']:6.2f}; {common}; N {p['fac_min_normal']:.2f} vs "
            f"{p['other_min_normal']:.2f}; {p['fac_sim_status']} ({p['fac_sim_duration']:.1f})"
            f" / {p['other_sim_status']} ({p['other_sim_duration']:.1f}); better: lift-off "
            f"{word[p['less_lift_off']]}, common {word[p['less_lift_off_common']]}, least N "
            f"{word[p['higher_min_normal']]}")
    c = answer["counts"]

    def tally(key: str) -> str:
        t = c[key]
        return f"fac {t['fac_better']}, tie {t['tie']}, {other} {t['fac_worse']}"

    lines.append(f"  less lift-off, whole runs: {tally('less_lift_off')}; per second: "
                 f"{tally('less_lift_off_share')}; common window: "
                 f"{tally('less_lift_off_common')}")
    lines.append(f"  higher least normal force: {tally('higher_min_normal')}; completed in "
                 f"simulation: fac {c['fac_completed']}, {other} {c['other_completed']}; "
                 f"completed with no lift-off: fac {c['fac_completed_no_lift_off']}, {other} "
                 f"{c['other_completed_no_lift_off']}")
    return "\n".join(lines)


def write_rows(rows: Sequence[dict[str, Any]], answers: Sequence[dict[str, Any]],
               out: pathlib.Path, command: dict[str, Any]) -> None:
    """``out/rows.json`` (rows, answers, the options) and ``out/rows.csv`` (the rows)."""
    write_text_atomic(out / "rows.json", json.dumps(
        {"options": command, "rows": list(rows), "answers": list(answers)}, indent=2) + "\n")
    with open(out / "rows.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(ROW_KEYS))
        writer.writeheader()
        writer.writerows(rows)


def _sag(sim: mm_fac.SimSettings) -> str:
    return "the robot's" if sim.static_sag is None else f"{sim.static_sag:g} m"


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, int_at_least, names, positive_float

    parser = Parser(prog="python -m planners.tools.sim_paper_claim",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--scenarios", type=names("--scenarios"), default=list(SCENARIOS),
                        help="comma list of scenarios (default: the six paper ones)")
    parser.add_argument("--metrics", type=names("--metrics"), default=list(METRICS),
                        help="comma list of node metrics (default: fac,distance,tipover)")
    parser.add_argument("--planner", choices=("greedy", "search"), default="greedy",
                        help="planning algorithm (default: greedy, the paper's)")
    parser.add_argument("--max-steps", type=int_at_least("--max-steps", 1), default=None,
                        help="step budget of each plan (default: the scenario's, 200)")
    parser.add_argument("--time-limit", type=positive_float("--time-limit"), default=None,
                        help="wall-clock limit of each search [s] (default: the scenario's)")
    parser.add_argument("--max-expansions", type=int_at_least("--max-expansions", 0),
                        default=None, help="node budget of each search (default: the "
                        "scenario's, none)")
    parser.add_argument("--static-sag", type=positive_float("--static-sag"), default=None,
                        help="each wheel's spring sags this much [m] under an equal share of "
                             "the weight (default: the simulator's, 0.01)")
    parser.add_argument("--suspension-travel", type=positive_float("--suspension-travel"),
                        default=None, help="travel of each spring either way [m] (default: "
                        "the simulator's, 0.08)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="write rows.json, rows.csv and every trajectory and simulation "
                             "there (replaced; default: nothing written)")
    add_json(parser)
    args = parser.parse_args(argv)
    known = planners.list_scenarios()
    for name in args.scenarios:
        if name not in known:
            parser.error(f"--scenarios: unknown scenario {name!r}; shipped: {known}")
    for metric in args.metrics:
        if metric not in planners.METRICS:
            parser.error(f"--metrics: unknown metric {metric!r}; choose from "
                         f"{list(planners.METRICS)}")
    out = None if args.out is None else pathlib.Path(args.out)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    changes = {k: v for k, v in (("static_sag", args.static_sag),
                                 ("suspension_travel", args.suspension_travel)) if v is not None}
    settings = mm_fac.SimSettings(**changes) if changes else None
    began = time.perf_counter()
    rows, profiles = run_all(args.scenarios, args.metrics, args.planner, args.max_steps,
                             args.time_limit, args.max_expansions, settings, out,
                             report=lambda line: print(line, file=sys.stderr, flush=True))
    answers = [verdict(rows, other, profiles) for other in ("distance", "tipover")
               if "fac" in args.metrics and other in args.metrics]
    if out is not None:
        write_rows(rows, answers, out, {k: v for k, v in vars(args).items() if k != "json"})
    if args.json:
        print(json.dumps({"rows": rows, "answers": answers, "statuses": list(STATUSES)}))
        return 0
    print(format_table(rows))
    sim = mm_fac.SimSettings(**changes)
    print(f"{len(rows)} jobs in {time.perf_counter() - began:.0f} s; planner {args.planner}; "
          f"suspension: static sag {_sag(sim)}, travel at least {sim.suspension_travel:g} m; "
          "lift s, worst: lift-off seconds summed over the wheels and of the worst wheel; share: "
          "over sim duration x wheels; N min: least filtered normal force; fric: max |F_t| / "
          "(rho N)")
    if any(r["sim_steps"] == 0 for r in rows):
        print("!: the simulation ended in its settling, before the trajectory began (its numbers "
              "are zeros, not a clean run)")
    if not answers:
        return 0
    print("\nDoes FAC planning keep the wheels down where distance-only planning does not?")
    for answer in answers:
        print(format_verdict(answer))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
