"""Which contact model predicts the simulator: ``python -m planners.tools.sim_survey``.

Every contact model judges states by its own equations; this survey asks MuJoCo
(:mod:`mm_fac.sim`, which shares none of them) what happens there, and counts how often each
model's verdict agrees.

**Parked states** (``--parked``, the default): robots (:data:`ROBOTS`) standing with their
wheels braked on planes (slopes :data:`SLOPES_DEG` facing :data:`FACING_DEG` from uphill) and
on sinusoids (:data:`SINUSOIDS`, seeded random poses; plus the sinusoid state of the
contact-model issue, where ``lateral`` refuses rest and ``cwc`` accepts it), each simulated for
``--seconds`` after settling. The simulator calls the state *unstable* when the robot tips,
loses contact or diverges, when a wheel is off the ground (filtered normal below 2 % of an equal
share) for more than 0.05 s, slides (its contact point faster than 0.05 m/s beyond the sideways
scrub ``|heading_rate| |x_i|`` a skid-steer wheel needs to turn) for more than 0.1 s,
or the chassis drifts more than 2 cm. A model calls it *stable* when rest (``u = 0``) satisfies
its stability constraints (``G 0 <= h``). Per model: the confusion table (``both_stable``,
``model_only`` (the model says stable, the simulator not), ``sim_only``, ``both_unstable``),
the agreement, and the RMS error of the normal forces at rest [N] over the states the
simulator holds (its mean over the last 0.3 s).

**Planned paths** (``--trajectories RUN.npz ...``): each executed in the simulator; a model
calls the path stable when every state's recorded control satisfies its constraints; the
simulator when it completes with no wheel off the ground for more than 0.05 s and no slide
beyond 0.1 s; and the RMS error of each model's normal forces at the simulated states.

Writes ``parked.csv``, ``paths.csv`` and ``summary.json`` into ``--out`` (default
``sim-survey/``); prints the tables. ``--quick`` runs a fifth of the parked states.
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import mm_fac as mf
from mm_fac.conventions import CONTACT_MODELS
from mm_fac.errors import MmFacError
from mm_fac.physics.contact import ContactModel
from mm_fac.sim import SimResult, SimSettings, simulate, simulate_parked
from mm_fac.sim.run import model_label
from planners.cli.options import Parser

ROBOTS: dict[str, tuple[str, bool]] = {
    "paper base": ("paper", False),
    "paper + arm": ("paper", True),
    "husky_ur5": ("husky_ur5", True),
    "tiago": ("tiago", True),
}
"""Label: (robot, with its arm). Arms stand at their home angles."""

SLOPES_DEG = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0)
FACING_DEG = (0.0, 45.0, 90.0, 135.0, 180.0)
SINUSOIDS: dict[str, mf.Sinusoid] = {
    "issue": mf.Sinusoid(0.3, 1.1, 0.4, 0.7),
    "demo": mf.Sinusoid(0.3, 0.5, 0.3, 0.5),
    "rough": mf.Sinusoid(0.45, 0.8, 0.35, 0.6),
}
POSES_PER_SINUSOID = 8
ISSUE_STATE = (-2.4, -1.04, math.radians(-179.0))
"""The parked state of the contact-model issue, on the ``issue`` sinusoid."""

LIFT_OFF_SECONDS = 0.05
SLIDE_SECONDS = 0.1
DRIFT = 0.02


def models(rho: float) -> dict[str, ContactModel]:
    """The models compared, by label: every model of CONTACT_MODELS and the paper's smooth one."""
    out = {name: ContactModel(name, rho=rho) for name in CONTACT_MODELS}
    out["paper-smooth"] = ContactModel("paper", rho=rho, inverse="smooth")
    return out


@dataclass(frozen=True)
class Case:
    """One parked state: a robot on a terrain at ``(x, y, heading)`` [m, m, rad]."""

    robot: str
    terrain: str
    x: float
    y: float
    heading: float


def parked_cases(quick: bool = False, seed: int = 0) -> list[Case]:
    """The parked states of the module docstring (``quick``: every fifth)."""
    rng = np.random.default_rng(seed)
    cases = []
    for label in ROBOTS:
        for slope in SLOPES_DEG:
            for facing in FACING_DEG:
                cases.append(Case(label, f"plane:slope_deg={slope:g},dir_deg=0", 0.0, 0.0,
                                  math.radians(facing)))
        for terrain in SINUSOIDS.values():
            for x, y, heading in rng.uniform([-5, -5, -np.pi], [5, 5, np.pi],
                                             size=(POSES_PER_SINUSOID, 3)):
                cases.append(Case(label, terrain.spec, float(x), float(y), float(heading)))
        cases.append(Case(label, SINUSOIDS["issue"].spec, *ISSUE_STATE))
    return cases[::5] if quick else cases


def sim_unstable(result: SimResult) -> tuple[bool, str]:
    """The simulator's verdict on a parked state or a path, and why (module docstring)."""
    summary = result.summary
    if result.status != "completed":
        return True, result.status
    if max(summary["lift_off_seconds"]) > LIFT_OFF_SECONDS:
        return True, "lift-off"
    if max(summary["excess_slide_seconds"]) > SLIDE_SECONDS:
        return True, "slide"
    if result.metadata.get("parked") and len(result.x) and math.hypot(
            result.x[-1] - result.x[0], result.y[-1] - result.y[0]) > DRIFT:
        return True, "drift"
    return False, "holds"


def run_parked(cases: Sequence[Case], seconds: float, rho: float,
               log: Any = sys.stderr) -> list[dict[str, Any]]:
    """One row per case: the simulator's verdict and loads, each model's verdict and loads."""
    robots: dict[str, mf.Robot] = {}
    compared = models(rho)
    rows = []
    for number, case in enumerate(cases, 1):
        name, with_arm = ROBOTS[case.robot]
        if case.robot not in robots:
            robots[case.robot] = mf.load_robot(name, with_arm=with_arm, visuals=False)
        robot = robots[case.robot]
        terrain = mf.parse_terrain(case.terrain)
        state = mf.State(case.x, case.y, case.heading, arm_angles=robot.arm_home)
        began = time.perf_counter()
        row: dict[str, Any] = {"robot": case.robot, "terrain": case.terrain, "x": case.x,
                               "y": case.y, "heading_deg": math.degrees(case.heading)}
        try:
            result = simulate_parked(robot, terrain, state, duration=seconds,
                                     settings=SimSettings(rho=rho), contact_models=())
        except MmFacError as error:
            print(f"[{number}/{len(cases)}] {case}: skipped ({error})", file=log)
            continue
        unstable, why = sim_unstable(result)
        tail = result.normal[result.t >= result.t[-1] - 0.3] if len(result.t) else None
        row.update(sim_unstable=unstable, sim_why=why, sim_seconds=time.perf_counter() - began)
        u = np.zeros(2 + robot.n_arm)
        for label, contact in compared.items():
            smap = mf.stability_map(robot, terrain, state, contact)
            row[f"{label}_stable"] = bool(smap.forces.feasible(u))
            predicted = smap.forces.normal(u)
            if not unstable and tail is not None:
                row[f"{label}_rms"] = float(np.sqrt(np.mean((predicted - tail.mean(axis=0))**2)))
        rows.append(row)
        print(f"[{number}/{len(cases)}] {case.robot} {case.terrain} "
              f"({case.x:.2f}, {case.y:.2f}, {math.degrees(case.heading):.0f} deg): "
              f"sim {why}", file=log)
    return rows


def run_paths(paths: Iterable[str], rho: float | None = None,
              log: Any = sys.stderr) -> list[dict[str, Any]]:
    """One row per trajectory file: the simulator's verdict, each model's, their RMS errors."""
    rows = []
    loaded = [(path, mf.Trajectory.load(path)) for path in paths]  # every file first
    for path, trajectory in loaded:
        info_rho = trajectory.info.contact.rho if rho is None else rho
        compared = models(info_rho)
        result = simulate(trajectory, settings=SimSettings(rho=info_rho),
                          contact_models=list(compared.values()))
        unstable, why = sim_unstable(result)
        robot, terrain = trajectory.info.rebuild()
        row: dict[str, Any] = {"trajectory": str(path), "robot": robot.name,
                               "terrain": terrain.spec, "planned_with":
                               trajectory.metadata["contact"]["name"],
                               "sim_unstable": unstable, "sim_why": why,
                               "sim_seconds": result.summary["seconds"]}
        for label, contact in compared.items():
            stable = True
            for k in range(len(trajectory.time)):
                state = trajectory.state(k)
                smap = mf.stability_map(robot, terrain, state, contact)
                if not smap.forces.feasible(trajectory.controls[k]):
                    stable = False
                    break
            row[f"{label}_stable"] = stable
            row[f"{label}_rms"] = result.summary["normal_rms_error"].get(model_label(contact))
        rows.append(row)
        print(f"{path}: sim {why}", file=log)
    return rows


def confusion(rows: Sequence[dict[str, Any]], labels: Iterable[str]) -> dict[str, Any]:
    """Per model: the confusion counts, the agreement and the mean RMS normal error [N]."""
    out = {}
    for label in labels:
        sim_stable = np.array([not r["sim_unstable"] for r in rows], dtype=bool)
        model_stable = np.array([r[f"{label}_stable"] for r in rows], dtype=bool)
        errors = [r[f"{label}_rms"] for r in rows if r.get(f"{label}_rms") is not None]
        out[label] = {
            "both_stable": int(np.count_nonzero(sim_stable & model_stable)),
            "model_only": int(np.count_nonzero(~sim_stable & model_stable)),
            "sim_only": int(np.count_nonzero(sim_stable & ~model_stable)),
            "both_unstable": int(np.count_nonzero(~sim_stable & ~model_stable)),
            "agreement": float(np.mean(sim_stable == model_stable)) if rows else None,
            "rms_normal_error": float(np.sqrt(np.mean(np.square(errors)))) if errors else None,
            "rms_states": len(errors),
        }
    return out


def _table(title: str, table: dict[str, Any]) -> str:
    lines = [title, f"{'model':<14}{'both ok':>8}{'model ok':>9}{'sim ok':>8}{'both no':>8}"
             f"{'agree':>8}{'RMS N':>9}"]
    for label, row in table.items():
        rms = "n/a" if row["rms_normal_error"] is None else f"{row['rms_normal_error']:.2f}"
        lines.append(f"{label:<14}{row['both_stable']:>8}{row['model_only']:>9}"
                     f"{row['sim_only']:>8}{row['both_unstable']:>8}"
                     f"{row['agreement']:>8.3f}{rms:>9}")
    return "\n".join(lines)


def _write_csv(path: pathlib.Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        return
    keys = sorted({k for row in rows for k in row})
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the survey (module docstring)."""
    parser = Parser(prog="python -m planners.tools.sim_survey", description=__doc__.split(
        "\n")[0])
    parser.add_argument("--no-parked", action="store_true", help="skip the parked states")
    parser.add_argument("--quick", action="store_true", help="a fifth of the parked states")
    parser.add_argument("--seconds", type=float, default=1.0,
                        help="parked time after settling [s] (default: %(default)s)")
    parser.add_argument("--rho", type=float, default=mf.ContactModel().rho,
                        help="friction of the parked states (default: %(default)s)")
    parser.add_argument("--trajectories", nargs="*", default=(), metavar="RUN.npz",
                        help="planned trajectories to execute")
    parser.add_argument("--out", default="sim-survey", help="folder of the results")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    summary: dict[str, Any] = {}
    labels = list(models(args.rho))
    if not args.no_parked:
        parked = run_parked(parked_cases(args.quick), args.seconds, args.rho)
        _write_csv(out / "parked.csv", parked)
        summary["parked"] = confusion(parked, labels)
        summary["parked_states"] = len(parked)
        summary["parked_by_robot"] = {
            robot: confusion([r for r in parked if r["robot"] == robot], labels)
            for robot in ROBOTS}
        (out / "summary.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    if args.trajectories:
        paths = run_paths(args.trajectories)
        _write_csv(out / "paths.csv", paths)
        summary["paths"] = confusion(paths, labels)
        summary["path_rows"] = paths
    summary["seconds"] = time.perf_counter() - began
    (out / "summary.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    if args.json:
        print(json.dumps(summary))
        return 0
    if "parked" in summary:
        print(_table(f"parked states ({summary['parked_states']})", summary["parked"]))
        for robot, table in summary["parked_by_robot"].items():
            print(_table(f"  {robot}", table))
    if "paths" in summary:
        print(_table(f"planned paths ({len(summary['path_rows'])})", summary["paths"]))
    print(f"written {out}/ in {summary['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
