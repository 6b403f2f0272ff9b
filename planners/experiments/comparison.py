"""The paper's comparisons for a scenario, with figures and summary tables (sections 6.1-6.4).

- base scenarios: the scenario's planner (``search`` by default, ``greedy`` for the paper's
  incremental one) with the ``fac``, ``distance`` and ``tipover`` metrics (Figs. 5-11);
- mobile-manipulator scenarios: the free arm from each initial arm configuration (``X_m0``,
  ``X_m1``, Fig. 13), the base alone (``X_v``), the ``tipover`` metric with the free arm
  (Fig. 16), the base alone placed along ``X_m0`` (Fig. 14a-b), locked arm configurations
  along ``X_m0`` (Fig. 14c), and Table 3 at the first state where the base alone loses
  feasibility.

Everything lands in one folder: PNG figures, ``summary.md``/``summary.csv``, the trajectories
(``.npz``), and for the demo a static 3D page.
"""

from __future__ import annotations

import json
import math
import pathlib
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mm_fac.errors import InputError, TrajectoryFileError
from mm_fac.files import write_text_atomic
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import stability_map
from mm_fac.trajectory import Trajectory
from planners.experiments.runs import fac_along, run_plan, summary
from planners.experiments.scenario import Scenario


@dataclass
class Comparison:
    """What a comparison produced.

    Attributes
    ----------
    trajectories : dict
        Label -> trajectory.
    rows : list of dict
        Summary rows (see :func:`planners.experiments.runs.summary`: the least SSM, NESM
        and tipping energy along each run among them).
    files : list of pathlib.Path
        Everything written.
    extras : dict
        JSON-ready numbers (Table 3, locked sweep, base-only FAC along the free-arm run).
    """

    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    rows: list[dict[str, Any]] = field(default_factory=list)
    files: list[pathlib.Path] = field(default_factory=list)
    extras: dict[str, Any] = field(default_factory=dict)


SUMMARY_OMIT_IF_CONSTANT = ("planner",)
"""Columns of ``summary.md``/``summary.csv`` left out when every run has the same value: the
algorithm (the scenario's, the same throughout); the ``metric`` column tells the runs
apart."""


def _file_name(label: str) -> str:
    return label.replace(" ", "_").replace(",", "_") + ".npz"


def _save(comparison: Comparison, out: pathlib.Path, label: str, trajectory: Trajectory,
          overwrite: bool) -> None:
    comparison.trajectories[label] = trajectory
    comparison.rows.append(summary(label, trajectory))
    comparison.files.append(trajectory.save(out / _file_name(label), overwrite=overwrite))


Run = tuple[str, str, str, str | None]
"""One planning run of a comparison: (label, metric, arm variant, arm start)."""


def _prepare(out_dir: str | pathlib.Path, runs: list[Run], overwrite: bool) -> pathlib.Path:
    """The output folder, created, after the checks that need no planning.

    Refuses a folder that is a file, and (unless ``overwrite``) one already holding a
    trajectory file of ``runs``.
    """
    out = pathlib.Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {str(out)!r} exists and is not a folder")
    if not overwrite:
        existing = [name for name in (_file_name(r[0]) for r in runs) if (out / name).exists()]
        if existing:
            raise TrajectoryFileError(
                f"{out} already holds {', '.join(existing)}; pass overwrite=True (CLI: "
                "--overwrite) to replace them")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _figures(comparison: Comparison, scenario: Scenario, out: pathlib.Path,
             main_label: str) -> None:
    from mm_fac.viz.figures import plots, tables

    terrain = scenario.terrain()
    trajectories = comparison.trajectories
    files = comparison.files
    plots.plot_paths_on_terrain(terrain, trajectories, start=scenario.start[:2],
                                goal=scenario.goal, path=out / "paths.png", heading_every=10)
    files.append(out / "paths.png")
    plots.plot_stability_along(trajectories, path=out / "stability.png")
    plots.plot_margins_along(trajectories, path=out / "margins.png")
    files.extend([out / "stability.png", out / "margins.png"])
    main = trajectories[main_label]
    offsets = load_robot(scenario.robot_name, with_arm=False, visuals=False).wheels
    plots.plot_posture_comparison(terrain, main, offsets, path=out / "posture.png")
    plots.plot_wheel_forces(main, path=out / "wheel_forces.png")
    files.extend([out / "posture.png", out / "wheel_forces.png"])
    if main.arm_angles.shape[1]:
        plots.plot_arm_angles(main, path=out / "arm_angles.png")
        files.append(out / "arm_angles.png")
    tables.write_summary_table(comparison.rows, out / "summary.md", out / "summary.csv",
                               omit_if_constant=SUMMARY_OMIT_IF_CONSTANT)
    files.extend([out / "summary.md", out / "summary.csv"])


MANIPULATOR_RUNS = ("free", "none", "tipover", "distance")
"""The mobile-manipulator runs of :func:`compare`: free arm from each arm start, the base
alone, and the ``tipover`` and ``distance`` metrics with the free arm."""


def compare_runs(scenario: Scenario, runs: tuple[str, ...] = MANIPULATOR_RUNS) -> list[Run]:
    """The planning runs :func:`compare` makes, in order: (label, metric, arm, arm start).

    The label names the run in the rows, the figures and the trajectory file
    (``label.npz``, spaces and commas as ``_``).
    """
    if not scenario.with_arm:
        return [(metric, metric, "none", None) for metric in ("fac", "distance", "tipover")]
    arm_starts = list(scenario.arm_starts) or [None]
    planned: list[Run] = [(f"fac free {s}" if s else "fac free", "fac", "free", s)
                          for s in arm_starts]
    if "none" in runs:
        planned.append(("fac none X_v", "fac", "none", None))
    for metric in ("tipover", "distance"):
        if metric in runs:
            planned.append((f"{metric} free", metric, "free", arm_starts[0]))
    return planned


def compare(scenario: Scenario, out_dir: str | pathlib.Path, quiet: bool = True,
            overwrite: bool = False, locked: bool = True,
            runs: tuple[str, ...] = MANIPULATOR_RUNS, optimize: bool = False) -> Comparison:
    """Run the paper's comparisons for ``scenario`` and write everything into ``out_dir``.

    ``runs`` selects the mobile-manipulator runs (a subset of :data:`MANIPULATOR_RUNS`;
    ``"free"`` is always run); ``locked`` adds the locked configurations along the free-arm
    trajectory (Fig. 14c). ``optimize`` adds the first run's re-timing and its optimisation
    (:func:`add_optimized`) to the figures, the table and a 3D page. Without ``overwrite``, an
    existing trajectory file of one of the runs (:func:`compare_runs`) is refused before any
    planning.
    """
    planned = compare_runs(scenario, runs)
    out = _prepare(out_dir, planned, overwrite)
    comparison = Comparison()
    for label, metric, arm, arm_start in planned:
        _save(comparison, out, label, run_plan(scenario, metric, arm, arm_start, quiet=quiet),
              overwrite)
    first = planned[0][0]
    if optimize:
        add_optimized(comparison, out, first, overwrite)
    _figures(comparison, scenario, out, first)
    if scenario.with_arm:
        _manipulator_analysis(comparison, scenario, out, first, locked)
    return _finish(comparison, out)


def add_optimized(comparison: Comparison, out: pathlib.Path, label: str,
                  overwrite: bool = False) -> None:
    """Re-time and optimise the run ``label`` (:func:`mm_fac.optimize.optimize_trajectory`).

    Adds ``"<label> re-timed"`` (the path re-timed under the cwc condition, the optimiser's
    warm start) and, when the optimum passed its independent check, ``"<label> optimised"``
    to the comparison's trajectories and rows, writes ``optimized_view.html`` (the three in
    one static meshcat page), and records the optimiser's numbers in
    ``extras["optimization"]`` (an optimum that failed its check is recorded there, not
    added).
    """
    from mm_fac.optimize import optimize_trajectory
    from mm_fac.viz.meshcat.view import write_static_html

    result = optimize_trajectory(comparison.trajectories[label], start="rest", end="rest")
    shown = [label]
    if result.retimed is not None:
        _save(comparison, out, f"{label} re-timed", result.retimed, overwrite)
        shown.append(f"{label} re-timed")
    if result.status == "solved":
        _save(comparison, out, f"{label} optimised", result.trajectory, overwrite)
        shown.append(f"{label} optimised")
    comparison.extras["optimization"] = {"run": label, **result.summary()}
    page = out / "optimized_view.html"
    write_static_html([comparison.trajectories[k] for k in shown], page,
                      names=[k.replace(" ", "_") for k in shown], overwrite=overwrite,
                      color_by="fac")
    comparison.files.append(page)


def _manipulator_analysis(comparison: Comparison, scenario: Scenario, out: pathlib.Path,
                          first: str, locked: bool) -> None:
    """Figs. 14a-c and Table 3 along the first free-arm trajectory."""
    from mm_fac.viz.figures import plots, tables

    terrain = scenario.terrain()
    free = comparison.trajectories[first]
    base = load_robot(scenario.robot_name, with_arm=False, visuals=False)
    along = {"mobile manipulator": free.normalized_fac,
             "base alone on the same states": fac_along(base, terrain, free)}
    if locked and scenario.locked_configurations:
        robot = scenario.robot()
        for name, angles in scenario.locked_configurations.items():
            along[f"locked {name}"] = fac_along(robot.locked(angles), terrain, free)
    plots.plot_locked_sweep(along, path=out / "fac_along_free_arm.png")
    comparison.files.append(out / "fac_along_free_arm.png")
    comparison.extras["fac_along_free_arm"] = {
        k: {"min": float(v.min()), "mean": float(v.mean()),
            "states_with_fac_0": int(np.sum(v == 0))} for k, v in along.items()}
    base_only = along["base alone on the same states"]
    zero = np.flatnonzero(base_only == 0)
    # the paper's state: the first where the base alone loses feasibility; if it never does,
    # the state where its FAC is least (and the table says so)
    k = int(zero[0]) if zero.size else int(np.argmin(base_only))
    state = free.state(k)
    contact = free.info.contact
    base_state = replace(state, arm_angles=np.zeros(0), arm_rates=np.zeros(0))
    base_map = stability_map(base, terrain, base_state, contact)
    u_base = free.controls[k][:2]
    table = tables.table3((base_map.forces.normal(u_base), base_map.forces.traction(u_base)),
                          (free.normal[k], free.traction[k]), contact.rho)
    heading = (f"State {k} (x = {state.x:.3f} m, y = {state.y:.3f} m): "
               + ("the first state where the base alone loses feasibility"
                  if zero.size else "the base alone never loses feasibility along this "
                  f"trajectory; this is its least-FAC state (normalised FAC "
                  f"{base_only[k]:.3f})"))
    write_text_atomic(out / "table3.md", heading + "\n\n" + tables.table3_markdown(table) + "\n")
    tables.plot_table3(table, path=out / "table3.png")
    comparison.files.extend([out / "table3.md", out / "table3.png"])
    comparison.extras["table3"] = {
        "state": k, "base_loses_feasibility": bool(zero.size), "x": state.x, "y": state.y,
        "base_normalized_fac": float(base_only[k]),
        "base_min_N": table.base_min_normal, "base_max_T_minus_rhoN": table.base_max_slip,
        "manipulator_min_N": table.manipulator_min_normal,
        "manipulator_max_T_minus_rhoN": table.manipulator_max_slip}


def compare_locked_runs(scenario: Scenario) -> list[Run]:
    """The planning runs :func:`compare_locked` makes: the free arm, then each locked one."""
    planned: list[Run] = [("free arm", "fac", "free", next(iter(scenario.arm_starts), None))]
    for name, angles in scenario.locked_configurations.items():
        spec = "locked:" + ",".join(f"{math.degrees(a):.12g}" for a in angles)
        planned.append((f"locked {name}", "fac", spec, None))
    return planned


def compare_locked(scenario: Scenario, out_dir: str | pathlib.Path, quiet: bool = True,
                   overwrite: bool = False) -> Comparison:
    """Plan with each locked arm configuration of ``scenario`` and with the free arm.

    Without ``overwrite``, an existing trajectory file of one of the runs
    (:func:`compare_locked_runs`) is refused before any planning.
    """
    from mm_fac.viz.figures import plots, tables

    planned = compare_locked_runs(scenario)
    out = _prepare(out_dir, planned, overwrite)
    comparison = Comparison()
    for label, metric, arm, arm_start in planned:
        _save(comparison, out, label, run_plan(scenario, metric, arm, arm_start, quiet=quiet),
              overwrite)
    plots.plot_paths_on_terrain(scenario.terrain(), comparison.trajectories,
                                start=scenario.start[:2], goal=scenario.goal,
                                path=out / "paths.png")
    plots.plot_stability_along(comparison.trajectories, path=out / "stability.png")
    tables.write_summary_table(comparison.rows, out / "summary.md", out / "summary.csv",
                               omit_if_constant=SUMMARY_OMIT_IF_CONSTANT)
    comparison.files.extend([out / "paths.png", out / "stability.png", out / "summary.md",
                             out / "summary.csv"])
    return _finish(comparison, out)


def _finish(comparison: Comparison, out: pathlib.Path) -> Comparison:
    extras_path = out / "extras.json"
    write_text_atomic(extras_path, json.dumps(comparison.extras, indent=2, sort_keys=True) + "\n")
    comparison.files.append(extras_path)
    return comparison
