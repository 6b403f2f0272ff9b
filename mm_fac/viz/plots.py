"""Figures of the paper's section 6 (Figs. 5-16, Table 3) and the summary table of ``compare``.

Every plotting function builds a :class:`matplotlib.figure.Figure` with an Agg canvas (no
pyplot, no global state: safe in threads and on CI), returns it, and, when given ``path``,
also saves it there as a PNG at :data:`DPI` dots per inch. Trajectories come labelled:
``dict[str, Trajectory]``, label -> trajectory; labels become legend entries.

Figure map:

- :func:`plot_paths_on_terrain` -- paths over the terrain's height map (Figs. 5a-b, 6, 7, 13),
- :func:`plot_stability_along` -- normalised FAC and tip-over margin (Figs. 5c-d, 8, 14, 16),
- :func:`plot_posture_comparison` -- exact vs closed-form roll, pitch, z (Fig. 9),
- :func:`plot_wheel_forces` -- ``N_i`` and ``|T_i| - rho N_i`` (Figs. 10-11, eq. 33),
- :func:`plot_arm_angles` -- arm joint angles (Fig. 15c),
- :func:`plot_locked_sweep` -- FAC for locked arm configurations (Fig. 14c),
- :func:`table3`, :func:`table3_markdown`, :func:`plot_table3` -- Table 3,
- :func:`write_summary_table` -- Markdown and CSV for ``mm-fac compare``.
"""

from __future__ import annotations

import csv
import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from mm_fac import posture
from mm_fac.errors import InputError
from mm_fac.robot import WHEEL_NAMES
from mm_fac.terrain import Terrain, parse_terrain
from mm_fac.trajectory import Trajectory

__all__ = [
    "DPI",
    "Table3",
    "first_zero_fac",
    "plot_arm_angles",
    "plot_locked_sweep",
    "plot_paths_on_terrain",
    "plot_posture_comparison",
    "plot_stability_along",
    "plot_table3",
    "plot_wheel_forces",
    "posture_differences",
    "table3",
    "table3_markdown",
    "write_summary_table",
]

DPI = 120
"""Resolution of saved PNGs [dots per inch]; a figure of ``w x h`` inches is ``120 w x 120 h``
pixels."""

PathLike = str | os.PathLike[str]
_X_AXES = ("step", "time")
_WHEEL_LABELS = tuple(name.replace("_", " ") for name in WHEEL_NAMES)
_GRID_POINTS = 160  # height samples per axis of the terrain map


# ---------------------------------------------------------------------------- helpers
def _figure(width: float, height: float) -> Figure:
    """A figure of ``width x height`` inches on its own Agg canvas."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _finish(fig: Figure, path: PathLike | None) -> Figure:
    """Save ``fig`` as a PNG at ``path`` (parent folders created) if given; return it."""
    if path is not None:
        target = pathlib.Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(target, dpi=DPI, format="png")
    return fig


def _check_trajectory(trajectory: object, name: str = "trajectory") -> Trajectory:
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"{name} must be a Trajectory, got {type(trajectory).__name__}")
    if trajectory.n_states == 0:
        raise InputError(f"{name} has no states")
    return trajectory


def _check_trajectories(trajectories: object) -> dict[str, Trajectory]:
    if not isinstance(trajectories, Mapping):
        raise InputError("trajectories must be a dict label -> Trajectory, got "
                         f"{type(trajectories).__name__}")
    if not trajectories:
        raise InputError("trajectories is empty: give at least one label -> Trajectory")
    return {str(label): _check_trajectory(t, f"trajectory {label!r}")
            for label, t in trajectories.items()}


def _abscissa(trajectory: Trajectory, x_axis: str) -> tuple[np.ndarray, str]:
    """Step index or time [s] of each state, and the axis label."""
    if x_axis not in _X_AXES:
        raise InputError(f"x_axis must be one of {_X_AXES}, got {x_axis!r}")
    if x_axis == "time":
        return np.asarray(trajectory.time, dtype=float), "time [s]"
    return np.arange(trajectory.n_states, dtype=float), "step"


def _metadata(trajectory: Trajectory, *keys: str, label: str = "trajectory") -> Any:
    """``trajectory.metadata[keys[0]][keys[1]]...``, or an InputError naming the missing key."""
    value: Any = trajectory.metadata
    for depth, key in enumerate(keys):
        if not isinstance(value, Mapping) or key not in value:
            where = "".join(f"[{k!r}]" for k in keys[: depth + 1])
            raise InputError(f"{label} metadata has no {where}")
        value = value[key]
    return value


def _as_terrain(terrain: Terrain | str) -> Terrain:
    if isinstance(terrain, Terrain):
        return terrain
    if isinstance(terrain, str):
        return parse_terrain(terrain)
    raise InputError(f"terrain must be a Terrain or a spec string, got {type(terrain).__name__}")


def _check_rho(rho: object) -> float:
    try:
        value = float(rho)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(rho, bool) or not (math.isfinite(value) and value > 0):
        raise InputError(f"rho must be a positive friction coefficient, got {rho!r}")
    return value


def _zero_line(ax: Axes) -> None:
    ax.axhline(0.0, color="0.3", linewidth=0.8, linestyle="--", label="_zero")


def _point(value: Sequence[float] | None, name: str) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size < 2 or not np.all(np.isfinite(arr[:2])):
        raise InputError(f"{name} must be finite (x, y) [m], got {value!r}")
    return arr[:2]


# ---------------------------------------------------------------------------- Figs. 5-7, 13
def _extent(terrain: Terrain, points: np.ndarray, margin: float
            ) -> tuple[float, float, float, float]:
    """Bounding box of ``points`` (n, 2) [m], grown and clipped to the terrain's bounds.

    Each side grows by ``margin`` [m] or 15 % of the span, whichever is larger.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    grow = np.maximum(margin, 0.15 * (hi - lo))
    lo, hi = lo - grow, hi + grow
    if terrain.bounds is not None:
        xmin, xmax, ymin, ymax = terrain.bounds
        lo = np.maximum(lo, (xmin, ymin))
        hi = np.minimum(hi, (xmax, ymax))
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def plot_paths_on_terrain(
    terrain: Terrain | str,
    trajectories: Mapping[str, Trajectory],
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    path: PathLike | None = None,
    *,
    heading_every: int = 0,
    margin: float = 1.0,
    extent: tuple[float, float, float, float] | None = None,
) -> Figure:
    """Paths ``(x, y)`` of the chassis CoM over the terrain's height map (Figs. 5a-b, 6, 7, 13).

    Parameters
    ----------
    terrain
        The ground, or its spec string (:func:`mm_fac.terrain.parse_terrain`).
    trajectories
        Label -> trajectory; one colour and one legend entry each.
    start, goal
        ``(x, y)`` [m] markers; ``None`` for none.
    path
        Where to save the PNG; ``None`` to only return the figure.
    heading_every
        Draw a heading arrow every ``heading_every`` states (0: none).
    margin
        Space around the paths, start and goal [m] (at least 15 % of their span); the map
        is clipped to the terrain's bounds when it has some.
    extent
        ``(xmin, xmax, ymin, ymax)`` [m] of the map, overriding the automatic box.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: filled height contours with a colour bar, contour lines, one line per
        trajectory (label = its label), start and goal markers.
    """
    ground = _as_terrain(terrain)
    trajs = _check_trajectories(trajectories)
    if int(heading_every) < 0:
        raise InputError(f"heading_every must be >= 0, got {heading_every!r}")
    if not (math.isfinite(margin) and margin >= 0):
        raise InputError(f"margin must be a finite length >= 0 m, got {margin!r}")
    start_xy, goal_xy = _point(start, "start"), _point(goal, "goal")
    if extent is None:
        points = [np.column_stack([t.x, t.y]) for t in trajs.values()]
        points += [p[None] for p in (start_xy, goal_xy) if p is not None]
        xmin, xmax, ymin, ymax = _extent(ground, np.concatenate(points), margin)
    else:
        xmin, xmax, ymin, ymax = (float(v) for v in extent)
    if not (xmax > xmin and ymax > ymin):
        raise InputError(f"map extent must have xmax > xmin and ymax > ymin, got "
                         f"{(xmin, xmax, ymin, ymax)}")
    gx, gy = np.meshgrid(np.linspace(xmin, xmax, _GRID_POINTS),
                         np.linspace(ymin, ymax, _GRID_POINTS))
    heights = ground.height(gx, gy)

    fig = _figure(7.0, 6.0)
    ax = fig.add_subplot()
    filled = ax.contourf(gx, gy, heights, levels=20, cmap="terrain", alpha=0.85)
    ax.contour(gx, gy, heights, levels=filled.levels, colors="k", linewidths=0.4, alpha=0.5)
    fig.colorbar(filled, ax=ax, label="terrain height [m]")
    colours = [f"C{i}" for i in range(10)]
    for i, (label, traj) in enumerate(trajs.items()):
        colour = colours[i % len(colours)]
        ax.plot(traj.x, traj.y, color=colour, linewidth=2.0, label=label)
        if heading_every:
            k = np.arange(0, traj.n_states, int(heading_every))
            ax.quiver(traj.x[k], traj.y[k], np.cos(traj.heading[k]), np.sin(traj.heading[k]),
                      color=colour, angles="xy", scale=25, width=0.004, label="_heading")
    if start_xy is not None:
        ax.plot(*start_xy, marker="o", markersize=9, color="w", markeredgecolor="k",
                linestyle="none", label="start")
    if goal_xy is not None:
        ax.plot(*goal_xy, marker="*", markersize=14, color="gold", markeredgecolor="k",
                linestyle="none", label="goal")
    ax.set(xlim=(xmin, xmax), ylim=(ymin, ymax), xlabel="x [m]", ylabel="y [m]", aspect="equal",
           title="paths on the terrain")
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path)


# ---------------------------------------------------------------------------- Figs. 5c-d, 8
def plot_stability_along(
    trajectories: Mapping[str, Trajectory],
    path: PathLike | None = None,
    *,
    x_axis: str = "step",
) -> Figure:
    """Normalised FAC and normalised tip-over margin along trajectories (Figs. 5c-d, 8, 14, 16).

    The tip-over margin is divided by ``metadata["flat_ground_tipover"]`` (its value at rest on
    flat ground). States with FAC 0 are marked with a black cross on the FAC panel.

    Parameters
    ----------
    trajectories
        Label -> trajectory.
    path
        Where to save the PNG.
    x_axis
        ``"step"`` (state index) or ``"time"`` [s].

    Returns
    -------
    matplotlib.figure.Figure
        Two axes, top FAC / flat-ground FAC, bottom margin / flat-ground margin; one line per
        trajectory labelled with its label, a dashed zero line on each.

    Raises
    ------
    InputError
        On empty input, or a trajectory without a positive finite ``flat_ground_tipover``.
    """
    trajs = _check_trajectories(trajectories)
    references = {}
    for label, traj in trajs.items():
        ref = _metadata(traj, "flat_ground_tipover", label=f"trajectory {label!r}")
        if not (isinstance(ref, int | float) and math.isfinite(ref) and ref > 0):
            raise InputError(f"trajectory {label!r} metadata['flat_ground_tipover'] must be a "
                             f"positive number [N rad], got {ref!r}")
        references[label] = float(ref)
    fig = _figure(8.0, 6.0)
    ax_fac, ax_tip = fig.subplots(2, 1, sharex=True)
    zero_label = "FAC = 0"
    xlabel = "step"
    for i, (label, traj) in enumerate(trajs.items()):
        xs, xlabel = _abscissa(traj, x_axis)
        colour = f"C{i % 10}"
        ax_fac.plot(xs, traj.normalized_fac, color=colour, label=label)
        ax_tip.plot(xs, traj.tipover_margin / references[label], color=colour, label=label)
        zero = traj.fac == 0
        if np.any(zero):
            ax_fac.plot(xs[zero], traj.normalized_fac[zero], linestyle="none", marker="x",
                        color="k", label=zero_label)
            zero_label = "_FAC = 0"
    for ax in (ax_fac, ax_tip):
        _zero_line(ax)
        ax.grid(alpha=0.3)
    ax_fac.set(ylabel="FAC / flat-ground FAC", title="normalised FAC")
    ax_tip.set(ylabel="margin / flat-ground margin", title="normalised tip-over margin",
               xlabel=xlabel)
    ax_fac.legend(loc="best", fontsize="small")
    return _finish(fig, path)


# ---------------------------------------------------------------------------- Fig. 9
def posture_differences(
    terrain: Terrain | str, trajectory: Trajectory, robot_wheel_offsets: ArrayLike
) -> tuple[posture.Posture, dict[str, float]]:
    """Closed-form posture along ``trajectory`` and its max distance to the recorded posture.

    Parameters
    ----------
    terrain
        The ground (or its spec string).
    trajectory
        Its ``roll``, ``pitch``, ``z`` are the exact posture.
    robot_wheel_offsets
        (4, 3) wheel contact points in B [m] (``Robot.wheel_offsets``), or a robot.

    Returns
    -------
    (Posture, dict)
        :func:`mm_fac.posture.closed_form` at the trajectory's ``(x, y, heading)``, and
        ``max |exact - closed form|`` per quantity: ``"roll"``, ``"pitch"`` [rad], ``"z"`` [m].
    """
    traj = _check_trajectory(trajectory)
    offsets = getattr(robot_wheel_offsets, "wheel_offsets", robot_wheel_offsets)
    closed = posture.closed_form(_as_terrain(terrain), offsets, traj.x, traj.y, traj.heading)
    diffs = {name: float(np.max(np.abs(getattr(traj, name) - getattr(closed, name))))
             for name in ("roll", "pitch", "z")}
    return closed, diffs


def plot_posture_comparison(
    terrain: Terrain | str,
    trajectory: Trajectory,
    robot_wheel_offsets: ArrayLike,
    path: PathLike | None = None,
    *,
    x_axis: str = "step",
) -> Figure:
    """Roll, pitch and z along a trajectory: exact (recorded) vs closed form (Fig. 9).

    Parameters
    ----------
    terrain
        The ground the trajectory was recorded on (or its spec string).
    trajectory
        Recorded trajectory (its posture is the exact one, eq. 3).
    robot_wheel_offsets
        (4, 3) wheel contact points in B [m], or a robot.
    path
        Where to save the PNG.
    x_axis
        ``"step"`` or ``"time"``.

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (roll [deg], pitch [deg], z [m]), each with lines ``"exact"`` and
        ``"closed form"`` and the max absolute difference in its title (see
        :func:`posture_differences`).
    """
    closed, diffs = posture_differences(terrain, trajectory, robot_wheel_offsets)
    xs, xlabel = _abscissa(trajectory, x_axis)
    fig = _figure(8.0, 8.0)
    axes = fig.subplots(3, 1, sharex=True)
    for ax, name in zip(axes, ("roll", "pitch", "z"), strict=True):
        scale, unit = (1.0, "m") if name == "z" else (180.0 / math.pi, "deg")
        ax.plot(xs, getattr(trajectory, name) * scale, color="C3", label="exact")
        ax.plot(xs, getattr(closed, name) * scale, color="C0", linestyle="--",
                label="closed form")
        ax.set(ylabel=f"{name} [{unit}]",
               title=f"{name}: max |exact - closed form| = {diffs[name] * scale:.3g} {unit}")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel(xlabel)
    return _finish(fig, path)


# ---------------------------------------------------------------------------- Figs. 10-11
def plot_wheel_forces(
    trajectory: Trajectory,
    rho: float | None = None,
    path: PathLike | None = None,
    *,
    x_axis: str = "step",
) -> Figure:
    """Permanent contact ``N_i > 0`` and no-slip ``|T_i| - rho N_i <= 0`` along a trajectory.

    Figs. 10-11 (eq. 33). For the ``lateral`` contact model a third panel shows the friction
    pyramid ``|T_i| + |L_i| - rho N_i <= 0``.

    Parameters
    ----------
    trajectory
        Recorded trajectory.
    rho
        Friction coefficient [-]; default ``metadata["settings"]["rho"]``.
    path
        Where to save the PNG.
    x_axis
        ``"step"`` or ``"time"``.

    Returns
    -------
    matplotlib.figure.Figure
        Two (paper model) or three (lateral model) axes, one line per wheel labelled with its
        name (``"front left"``, ...), a dashed zero line on each.
    """
    traj = _check_trajectory(trajectory)
    model = _metadata(traj, "settings", "contact_model")
    if rho is None:
        rho = _metadata(traj, "settings", "rho")
    rho = _check_rho(rho)
    xs, xlabel = _abscissa(traj, x_axis)
    normal, traction, lateral = traj.normal, traj.traction, traj.lateral
    panels = [(normal, "N_i [N]", "permanent contact: N_i > 0"),
              (np.abs(traction) - rho * normal, "|T_i| - rho N_i [N]",
               f"no slip: |T_i| - rho N_i <= 0 (rho = {rho:g})")]
    if model == "lateral":
        panels.append((np.abs(traction) + np.abs(lateral) - rho * normal,
                       "|T_i| + |L_i| - rho N_i [N]", "friction pyramid: |T_i| + |L_i| <= rho N_i"))
    fig = _figure(8.0, 2.8 * len(panels) + 0.4)
    axes = fig.subplots(len(panels), 1, sharex=True)
    for ax, (values, ylabel, title) in zip(axes, panels, strict=True):
        for i, wheel in enumerate(_WHEEL_LABELS):
            ax.plot(xs, values[:, i], color=f"C{i}", label=wheel)
        _zero_line(ax)
        ax.set(ylabel=ylabel, title=title)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="small", ncols=2)
    axes[-1].set_xlabel(xlabel)
    fig.suptitle(f"wheel forces ({model} contact model)")
    return _finish(fig, path)


# ---------------------------------------------------------------------------- Fig. 15c
def plot_arm_angles(
    trajectory: Trajectory,
    path: PathLike | None = None,
    *,
    joint_names: Sequence[str] | None = None,
    x_axis: str = "step",
) -> Figure:
    """Arm joint angles [deg] along a trajectory (Fig. 15c).

    Parameters
    ----------
    trajectory
        Trajectory of a robot with an arm.
    path
        Where to save the PNG.
    joint_names
        Legend labels, one per joint; default ``phi1, phi2, ...``.
    x_axis
        ``"step"`` or ``"time"``.

    Raises
    ------
    InputError
        If the trajectory has no arm, or ``joint_names`` has the wrong length.
    """
    traj = _check_trajectory(trajectory)
    n_arm = traj.arm_angles.shape[1]
    if n_arm == 0:
        raise InputError("trajectory has no arm (arm_angles has 0 columns): nothing to plot")
    names = [f"phi{j + 1}" for j in range(n_arm)] if joint_names is None else list(joint_names)
    if len(names) != n_arm:
        raise InputError(f"joint_names has {len(names)} names for {n_arm} arm joints")
    xs, xlabel = _abscissa(traj, x_axis)
    fig = _figure(8.0, 4.0)
    ax = fig.add_subplot()
    for j, name in enumerate(names):
        ax.plot(xs, np.degrees(traj.arm_angles[:, j]), color=f"C{j}", label=name)
    ax.set(xlabel=xlabel, ylabel="joint angle [deg]", title="arm joint angles")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path)


# ---------------------------------------------------------------------------- Fig. 14c
def plot_locked_sweep(results: Mapping[str, ArrayLike], path: PathLike | None = None) -> Figure:
    """Normalised FAC along one trajectory for several locked arm configurations (Fig. 14c).

    Parameters
    ----------
    results
        Label (e.g. ``"phi = (0, 90) deg"``) -> normalised FAC per state, all of one length.
    path
        Where to save the PNG.

    Returns
    -------
    matplotlib.figure.Figure
        One axes, one line per configuration against the step index; the title counts the
        configurations whose FAC stays above zero along the whole trajectory.
    """
    if not isinstance(results, Mapping) or not results:
        raise InputError("results must be a non-empty dict label -> normalised FAC per state")
    curves = {}
    for label, values in results.items():
        arr = np.asarray(values, dtype=float)
        if arr.ndim != 1 or arr.size == 0:
            raise InputError(f"results[{label!r}] must be a non-empty 1-D array, got shape "
                             f"{arr.shape}")
        curves[str(label)] = arr
    lengths = {label: arr.size for label, arr in curves.items()}
    if len(set(lengths.values())) != 1:
        raise InputError(f"results must all have one length (states of one trajectory), got "
                         f"{lengths}")
    fig = _figure(8.0, 4.5)
    ax = fig.add_subplot()
    for i, (label, arr) in enumerate(curves.items()):
        ax.plot(np.arange(arr.size), arr, color=f"C{i % 10}", label=label)
    _zero_line(ax)
    kept = sum(bool(np.all(arr > 0)) for arr in curves.values())
    ax.set(xlabel="step", ylabel="FAC / flat-ground FAC",
           title=f"locked arm: {kept} of {len(curves)} configurations keep FAC > 0 throughout")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path)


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
        if arr.shape != (4,) or not np.all(np.isfinite(arr)):
            raise InputError(f"{name} {label} must be 4 finite wheel forces [N], got shape "
                             f"{arr.shape}")
        arrays.append(arr)
    return arrays[0], arrays[1]


def first_zero_fac(trajectory: Trajectory) -> int | None:
    """Index of the first state with FAC 0 (where the base alone loses feasibility), or None."""
    zero = np.flatnonzero(_check_trajectory(trajectory).fac == 0)
    return int(zero[0]) if zero.size else None


def table3(base_only_forces: object, manipulator_forces: object, rho: float) -> Table3:
    """Table 3 from the wheel forces of both systems at one state.

    Parameters
    ----------
    base_only_forces, manipulator_forces
        ``(N, T)``: (4,) normal and traction forces [N] (or a dict with keys ``"normal"``,
        ``"traction"``), e.g. ``(traj.normal[k], traj.traction[k])`` at
        ``k = first_zero_fac(base_traj)``.
    rho
        Friction coefficient [-], > 0.
    """
    rho = _check_rho(rho)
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
    fig = _figure(6.0, 4.5)
    ax = fig.add_subplot()
    groups = np.arange(2)
    width = 0.38
    for i, (case, normal, slip) in enumerate(table.rows()):
        bars = ax.bar(groups + (i - 0.5) * width, [normal, slip], width, color=f"C{i}",
                      label=case)
        ax.bar_label(bars, fmt="%.4g", fontsize="small")
    _zero_line(ax)
    ax.set_xticks(groups, ["min N_i", f"max(|T_i| - {table.rho:g} N_i)"])
    ax.set(ylabel="force [N]", title="base alone vs mobile manipulator (Table 3)")
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path)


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
                        csv_path: PathLike) -> None:
    """Write the ``mm-fac compare`` summary as Markdown and CSV.

    Columns are the keys of the first row, in order; every row must have exactly these keys.
    Markdown shows floats to 4 significant digits; the CSV keeps their full ``repr`` (it
    parses back to the same float). ``None`` is an empty cell.

    Parameters
    ----------
    rows
        One dict per run, e.g. ``planner, arm, status, steps, path_length, planning_seconds,
        min_normalized_fac, mean_normalized_fac, min_tipover_margin, min_N, max_T_minus_rhoN``.
    markdown_path, csv_path
        Output files (parent folders are created).
    """
    if isinstance(rows, Mapping) or not isinstance(rows, Sequence) or not rows:
        raise InputError("rows must be a non-empty list of dicts (one per run)")
    if not all(isinstance(row, Mapping) for row in rows):
        raise InputError("every entry of rows must be a dict column -> value")
    columns = [str(k) for k in rows[0]]
    if not columns:
        raise InputError("rows[0] has no columns")
    table = []
    for r, row in enumerate(rows):
        keys = [str(k) for k in row]
        if set(keys) != set(columns) or len(keys) != len(columns):
            raise InputError(f"rows[{r}] has columns {keys}, expected {columns}")
        table.append([_cell(row[k], k, r) for k in columns])
    md = pathlib.Path(markdown_path)
    csv_target = pathlib.Path(csv_path)
    for target in (md, csv_target):
        target.parent.mkdir(parents=True, exist_ok=True)
    lines = ["| " + " | ".join(_markdown_cell(c) for c in columns) + " |",
             "| " + " | ".join("---" for _ in columns) + " |"]
    lines += ["| " + " | ".join(_markdown_cell(v) for v in values) + " |" for values in table]
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with csv_target.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        writer.writerows([["" if v is None else repr(v) if isinstance(v, float) else v
                           for v in values] for values in table])
