"""Plan, re-time, optimise: ``python -m planners.tools.optimize_survey``.

Cases: the demo's scenario (``mobile_manipulator``: base and free 2-DOF arm, from ``X_m0``) and
the first three start/goal pairs of :func:`planners.studies.definition.random_pairs` (seed 0) on
``paper_base_1`` (the base alone). Each is planned by the search (first path) under a
deterministic budget of :data:`MAX_EXPANSIONS` node expansions (and a generous time limit that
does not bind), with the contact wrench cone model (``cwc``, the condition the optimiser
imposes). Then :func:`mm_fac.optimize.optimize_trajectory` re-times the path (the warm start
and the upper bound on the duration) and optimises path, arm and timing together, from rest to
rest, minimum time. For planned, re-timed and optimised trajectories alike the table gives
duration, path length, and at their recorded states (each with its control) the least cwc
normal force and the worst cwc facet margin (:func:`mm_fac.optimize.check_states`); for the
optimum also the independent resampled check, IPOPT's iterations and time, and the NLP's
sizes. ``--plans DIR`` keeps the planned trajectories there and reuses them.
"""

from __future__ import annotations

import json
import pathlib
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mm_fac.optimize import check_states, optimize_trajectory
from mm_fac.trajectory import Trajectory
from planners.experiments.runs import run_plan
from planners.experiments.scenario import load_scenario
from planners.studies.definition import random_pairs

MAX_EXPANSIONS = 400
"""Node budget of each search (deterministic: a run it stops repeats exactly)."""
TIME_LIMIT = 600.0
"""The search's wall-clock limit [s]: set far above what the budget needs, so it never binds."""


def _cases() -> list[tuple[str, Any, str]]:
    """(label, scenario, arm) of every case."""
    budget = {"max_expansions": MAX_EXPANSIONS, "time_limit": TIME_LIMIT,
              "first_solution": True, "contact_model": "cwc"}
    cases = [("demo", load_scenario("mobile_manipulator").with_planner(**budget), "free")]
    base = load_scenario("paper_base_1").with_planner(**budget)
    for i, (start, goal) in enumerate(random_pairs(3, 0)):
        variant = replace(base, start=start, goal=goal, name=f"paper_base_1_pair{i}")
        cases.append((f"pair {i}", variant, "none"))
    return cases


def _measures(trajectory: Trajectory) -> dict[str, float]:
    """Duration, path length, least cwc normal force and worst facet margin at the states."""
    robot, terrain = trajectory.info.rebuild()
    states = [trajectory.state(k) for k in range(trajectory.n_states)]
    controls = np.array(trajectory.controls, dtype=float)
    controls[-1] = controls[-2] if trajectory.n_states > 1 else controls[-1]  # arriving
    margins, normals, _ = check_states(robot, terrain, states, controls,
                                       trajectory.info.contact.rho)
    return {"duration": trajectory.duration, "path_length": trajectory.path_length,
            "min_normal": float(np.min(normals)), "min_margin": float(np.min(margins))}


def _planned(label: str, scenario: Any, arm: str, plans: pathlib.Path | None
             ) -> tuple[Trajectory, float]:
    path = None if plans is None else plans / (label.replace(" ", "_") + ".npz")
    if path is not None and path.exists():
        return Trajectory.load(path), float("nan")
    began = time.perf_counter()
    planned = run_plan(scenario, "fac", arm)
    seconds = time.perf_counter() - began
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        planned.save(path)
    return planned, seconds


def survey(plans: pathlib.Path | None = None, objective: str = "time") -> list[dict[str, Any]]:
    """One row per case (module docstring)."""
    rows = []
    for label, scenario, arm in _cases():
        planned, planning_seconds = _planned(label, scenario, arm, plans)
        row: dict[str, Any] = {"case": label, "planner_status": planned.status,
                               "planning_seconds": planning_seconds,
                               "planned": _measures(planned)}
        result = optimize_trajectory(planned, objective=objective, start="rest", end="rest")
        row.update(result.summary())
        row["optimized"] = _measures(result.trajectory)
        row["retimed"] = (_measures(result.retimed) if result.retimed is not None
                          else {"duration": None})
        rows.append(row)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json

    parser = Parser(prog="python -m planners.tools.optimize_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--plans", type=pathlib.Path, default=None, metavar="DIR",
                        help="keep the planned trajectories in DIR and reuse them")
    parser.add_argument("--objective", choices=("time", "stability", "mixed"), default="time",
                        help="the optimiser's objective (default: %(default)s)")
    add_json(parser)
    args = parser.parse_args(argv)
    rows = survey(args.plans, args.objective)
    if args.json:
        print(json.dumps({"rows": rows}, default=float))
        return 0
    for r in rows:
        p, t, o = r["planned"], r["retimed"], r["optimized"]
        if t["duration"] is None:
            t = {"duration": float("nan"), "path_length": float("nan"),
                 "min_normal": float("nan"), "min_margin": float("nan")}
        print(f"{r['case']:<7} duration {p['duration']:.3f} -> {t['duration']:.3f} -> "
              f"{o['duration']:.3f} s (planned -> re-timed -> optimised) "
              f"[{r['status']}, IPOPT {r['solver_status']}]")
        print(f"        path {p['path_length']:.2f} -> {t['path_length']:.2f} -> "
              f"{o['path_length']:.2f} m; min N {p['min_normal']:.2f} -> "
              f"{t['min_normal']:.2f} -> {o['min_normal']:.2f} N; min cwc margin "
              f"{p['min_margin']:.3f} -> {t['min_margin']:.3f} -> {o['min_margin']:.3f} N")
        print(f"        resampled check: worst margin {r['min_margin']:.3g} N over "
              f"{r['samples_checked']} samples, {r['samples_failed']} failing, max "
              f"defect {r['max_defect']:.2g} m")
        print(f"        {r['iterations']} IPOPT iterations, solve {r['solve_seconds']:.1f} s "
              f"(setup {r['build_seconds']:.1f} s), {r['n_variables']} variables, "
              f"{r['n_constraints']} constraints, {r['n_intervals']} intervals")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
