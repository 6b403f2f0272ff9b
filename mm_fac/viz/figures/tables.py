"""Tables: the paper's Table 3 (base alone vs mobile manipulator) and the ``compare`` summary.

- :class:`Table3`, :func:`table3`, :func:`table3_markdown`, :func:`plot_table3` -- Table 3,
- :func:`first_zero_fac` -- the state where the base alone loses feasibility,
- :func:`write_summary_table` -- Markdown and CSV for ``mm-fac compare``.
"""

from __future__ import annotations

import csv
import pathlib
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from mm_fac.errors import InputError
from mm_fac.files import atomic_open, write_text_atomic
from mm_fac.robot.wheels import MIN_WHEELS
from mm_fac.trajectory import Trajectory
from mm_fac.viz.figures.figure import (
    PathLike,
    check_rho,
    check_trajectory,
    finish,
    new_figure,
    zero_line,
)


# ---------------------------------------------------------------------------- Table 3
@dataclass(frozen=True)
class Table3:
    """Table 3: the base alone vs the mobile manipulator at one state.

    Attributes
    ----------
    rho : float
        Friction coefficient [-].
    base_min_normal, manipulator_min_normal : float
        ``min_i N_i`` [N] (permanent contact needs it > 0).
    base_max_slip, manipulator_max_slip : float
        ``max_i (|T_i| - rho N_i)`` [N] (no slip needs it <= 0).
    """

    rho: float
    base_min_normal: float
    base_max_slip: float
    manipulator_min_normal: float
    manipulator_max_slip: float

    def rows(self) -> list[tuple[str, float, float]]:
        """``(case, min N_i, max(|T_i| - rho N_i))`` for the base, then the manipulator."""
        return [("only robot base", self.base_min_normal, self.base_max_slip),
                ("mobile manipulator", self.manipulator_min_normal, self.manipulator_max_slip)]


def _normal_traction(forces: object, name: str) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(forces, Mapping):
        missing = [k for k in ("normal", "traction") if k not in forces]
        if missing:
            raise InputError(f"{name} has no key(s) {missing}; give 'normal' and 'traction'")
        pair = (forces["normal"], forces["traction"])
    elif isinstance(forces, Sequence) and len(forces) == 2:
        pair = (forces[0], forces[1])
    else:
        raise InputError(f"{name} must be (N, T) or {{'normal': N, 'traction': T}}, got "
                         f"{type(forces).__name__}")
    arrays = []
    for label, value in zip(("N", "T"), pair, strict=True):
        arr = np.asarray(value, dtype=float)
        if arr.ndim != 1 or arr.shape[0] < MIN_WHEELS or not np.all(np.isfinite(arr)):
            raise InputError(f"{name} {label} must be n >= {MIN_WHEELS} finite wheel forces "
                             f"[N], got shape {arr.shape}")
        arrays.append(arr)
    if arrays[0].shape != arrays[1].shape:
        raise InputError(f"{name} N and T must have one force per wheel each, got shapes "
                         f"{arrays[0].shape} and {arrays[1].shape}")
    return arrays[0], arrays[1]


def first_zero_fac(trajectory: Trajectory) -> int | None:
    """Index of the first state with FAC 0 (where the base alone loses feasibility), or None."""
    zero = np.flatnonzero(check_trajectory(trajectory).fac == 0)
    return int(zero[0]) if zero.size else None


def table3(base_only_forces: object, manipulator_forces: object, rho: float) -> Table3:
    """Table 3 from the wheel forces of both systems at one state.

    Parameters
    ----------
    base_only_forces, manipulator_forces
        ``(N, T)``: (n,) normal and traction forces [N] (or a dict with keys ``"normal"``,
        ``"traction"``), e.g. ``(traj.normal[k], traj.traction[k])`` at
        ``k = first_zero_fac(base_traj)``.
    rho
        Friction coefficient [-], > 0.
    """
    rho = check_rho(rho)
    nb, tb = _normal_traction(base_only_forces, "base_only_forces")
    nm, tm = _normal_traction(manipulator_forces, "manipulator_forces")
    return Table3(float(rho), float(nb.min()), float(np.max(np.abs(tb) - rho * nb)),
                  float(nm.min()), float(np.max(np.abs(tm) - rho * nm)))


def table3_markdown(table: Table3) -> str:
    """Table 3 as a Markdown table (forces to 4 significant digits)."""
    lines = ["| case | min N_i [N] | max(\\|T_i\\| - rho N_i) [N] |", "| --- | ---: | ---: |"]
    lines += [f"| {case} | {n:.4g} | {s:.4g} |" for case, n, s in table.rows()]
    return "\n".join(lines) + "\n"


def plot_table3(table: Table3, path: PathLike | None = None) -> Figure:
    """Table 3 as grouped bars: ``min N_i`` and ``max(|T_i| - rho N_i)`` per system.

    Returns
    -------
    matplotlib.figure.Figure
        One axes with two bar containers (labels ``"only robot base"``, ``"mobile
        manipulator"``), values annotated, a dashed zero line.
    """
    fig = new_figure(6.0, 4.5)
    ax = fig.add_subplot()
    groups = np.arange(2)
    width = 0.38
    for i, (case, normal, slip) in enumerate(table.rows()):
        bars = ax.bar(groups + (i - 0.5) * width, [normal, slip], width, color=f"C{i}",
                      label=case)
        ax.bar_label(bars, fmt="%.4g", fontsize="small")
    zero_line(ax)
    ax.set_xticks(groups, ["min N_i", f"max(|T_i| - {table.rho:g} N_i)"])
    ax.set(ylabel="force [N]", title="base alone vs mobile manipulator (Table 3)")
    ax.legend(loc="best", fontsize="small")
    return finish(fig, path)


# ---------------------------------------------------------------------------- compare table
def _cell(value: object, key: str, row: int) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, str | bool | int | float):
        return value
    raise InputError(f"rows[{row}][{key!r}] must be a str, number, bool or None, got "
                     f"{type(value).__name__}")


def _markdown_cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value).replace("|", "\\|")


def write_summary_table(rows: Sequence[Mapping[str, object]], markdown_path: PathLike,
                        csv_path: PathLike, omit_if_constant: Collection[str] = ()) -> None:
    """Write the ``mm-fac compare`` summary as Markdown and CSV.

    Columns are the keys of the first row, in order; every row must have exactly these keys.
    A column named in ``omit_if_constant`` is left out of both files when every row has the
    same value in it (and other columns remain), e.g. ``("planner",)`` for rows of
    :func:`planners.experiments.runs.summary`, whose ``planner`` is one algorithm throughout while
    ``metric`` tells the runs apart. Markdown shows floats to 4 significant digits; the CSV
    keeps their full ``repr`` (it parses back to the same float). ``None`` is an empty cell.

    Parameters
    ----------
    rows
        One dict per run, e.g. the rows of :func:`planners.experiments.runs.summary`:
        ``label, planner, metric, variant, status, steps, path_length, duration, planning_seconds,
        min_normalized_fac, mean_normalized_fac, min_tipover_margin, min_normalized_tipover,
        min_ssm, min_nesm, min_tipping_energy, min_N, max_T_minus_rhoN, final_state_stable``.
    markdown_path, csv_path
        Output files (parent folders are created).
    omit_if_constant
        Columns to leave out when they hold one value only (default: none).
    """
    if isinstance(rows, Mapping) or not isinstance(rows, Sequence) or not rows:
        raise InputError("rows must be a non-empty list of dicts (one per run)")
    if not all(isinstance(row, Mapping) for row in rows):
        raise InputError("every entry of rows must be a dict column -> value")
    if isinstance(omit_if_constant, str):
        raise InputError("omit_if_constant must be a collection of column names, got the "
                         f"string {omit_if_constant!r}")
    columns = [str(k) for k in rows[0]]
    if not columns:
        raise InputError("rows[0] has no columns")
    table = []
    for r, row in enumerate(rows):
        keys = [str(k) for k in row]
        if set(keys) != set(columns) or len(keys) != len(columns):
            raise InputError(f"rows[{r}] has columns {keys}, expected {columns}")
        table.append([_cell(row[k], k, r) for k in columns])
    omit = {str(c) for c in omit_if_constant}
    constant = {c for i, c in enumerate(columns)
                if c in omit and all(values[i] == table[0][i] for values in table)}
    if constant and len(constant) < len(columns):
        keep = [i for i, c in enumerate(columns) if c not in constant]
        columns = [columns[i] for i in keep]
        table = [[values[i] for i in keep] for values in table]
    md = pathlib.Path(markdown_path)
    csv_target = pathlib.Path(csv_path)
    for target in (md, csv_target):
        target.parent.mkdir(parents=True, exist_ok=True)
    lines = ["| " + " | ".join(_markdown_cell(c) for c in columns) + " |",
             "| " + " | ".join("---" for _ in columns) + " |"]
    lines += ["| " + " | ".join(_markdown_cell(v) for v in values) + " |" for values in table]
    write_text_atomic(md, "\n".join(lines) + "\n")
    with atomic_open(csv_target, "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        writer.writerows([["" if v is None else repr(v) if isinstance(v, float) else v
                           for v in values] for values in table])
