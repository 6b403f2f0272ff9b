"""Figures of the paper's section 6 (Figs. 5-16) from trajectories.

Every plotting function builds a :class:`matplotlib.figure.Figure` with an Agg canvas (no
pyplot, no global state: safe in threads and on CI), returns it, and, when given ``path``,
also saves it there as a PNG at :data:`~mm_fac.viz.figures.figure.DPI` dots per inch.
Trajectories come labelled: ``dict[str, Trajectory]``, label -> trajectory; labels become
legend entries.

Figure map:

- :func:`plot_paths_on_terrain` -- paths over the terrain's height map (Figs. 5a-b, 6, 7, 13),
- :func:`plot_stability_along` -- normalised FAC and tip-over margin (Figs. 5c-d, 8, 14, 16),
- :func:`plot_margins_along` -- the static and energy stability margins [m] (beyond the paper),
- :func:`plot_posture_comparison` -- exact vs closed-form roll, pitch, z (Fig. 9),
- :func:`plot_wheel_forces` -- ``N_i`` and ``|T_i| - rho N_i`` (Figs. 10-11, eq. 33),
- :func:`plot_arm_angles` -- arm joint angles (Fig. 15c),
- :func:`plot_locked_sweep` -- FAC for locked arm configurations (Fig. 14c),
- :func:`posture_differences` -- the differences Fig. 9 plots.

Table 3 and the summary table of ``compare`` are in :mod:`mm_fac.viz.figures.tables`, the
shared figure helpers (:data:`~mm_fac.viz.figures.figure.DPI`, saving) in
:mod:`mm_fac.viz.figures.figure`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from mm_fac.errors import InputError
from mm_fac.motion import posture
from mm_fac.trajectory import Trajectory
from mm_fac.viz.figures.figure import (
    PathLike,
    check_rho,
    check_trajectory,
    finish,
    new_figure,
    zero_line,
)
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Terrain

__all__ = [
    "plot_arm_angles",
    "plot_locked_sweep",
    "plot_margins_along",
    "plot_paths_on_terrain",
    "plot_posture_comparison",
    "plot_stability_along",
    "plot_wheel_forces",
    "posture_differences",
]

_X_AXES = ("step", "time")
_GRID_POINTS = 160  # height samples per axis of the terrain map
UNKNOWN_COLOR, UNKNOWN_HATCH = "0.55", "xx"
"""Fill and hatch of unknown ground (an elevation map's NaN cells and the spline stencil
round them, where no height can be drawn) in :func:`plot_paths_on_terrain`."""
UNKNOWN_LABEL = "unknown ground"
"""Its legend entry."""


# ---------------------------------------------------------------------------- helpers

def _check_trajectories(trajectories: object) -> dict[str, Trajectory]:
    if not isinstance(trajectories, Mapping):
        raise InputError("trajectories must be a dict label -> Trajectory, got "
                         f"{type(trajectories).__name__}")
    if not trajectories:
        raise InputError("trajectories is empty: give at least one label -> Trajectory")
    return {str(label): check_trajectory(t, f"trajectory {label!r}")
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
        The ground, or its spec string (:func:`mm_fac.world.spec.parse_terrain`).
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
    heights = ground.known_height(gx, gy)  # NaN on an elevation map's unknown ground
    unknown = np.isnan(heights)

    fig = new_figure(7.0, 6.0)
    ax = fig.add_subplot()
    if not unknown.all():
        filled = ax.contourf(gx, gy, heights, levels=20, cmap="terrain", alpha=0.85)
        ax.contour(gx, gy, heights, levels=filled.levels, colors="k", linewidths=0.4,
                   alpha=0.5)
        fig.colorbar(filled, ax=ax, label="terrain height [m]")
    if unknown.any():
        ax.contourf(gx, gy, unknown.astype(float), levels=[0.5, 1.5], colors=[UNKNOWN_COLOR],
                    hatches=[UNKNOWN_HATCH], alpha=0.9)
        ax.add_patch(Rectangle((xmin, ymin), 0.0, 0.0, facecolor=UNKNOWN_COLOR,
                               hatch=UNKNOWN_HATCH, label=UNKNOWN_LABEL))  # legend entry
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
    return finish(fig, path)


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
    fig = new_figure(8.0, 6.0)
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
        zero_line(ax)
        ax.grid(alpha=0.3)
    ax_fac.set(ylabel="FAC / flat-ground FAC", title="normalised FAC")
    ax_tip.set(ylabel="margin / flat-ground margin", title="normalised tip-over margin",
               xlabel=xlabel)
    ax_fac.legend(loc="best", fontsize="small")
    return finish(fig, path)


def plot_margins_along(
    trajectories: Mapping[str, Trajectory],
    path: PathLike | None = None,
    *,
    x_axis: str = "step",
) -> Figure:
    """Static stability margin and NESM [m] along trajectories (the margins beside FAC).

    Each state's :attr:`~mm_fac.trajectory.Trajectory.ssm` and ``nesm``, with its applied
    control (along the net force of gravity, inertia and the arm's reaction). Two axes, top
    SSM, bottom NESM, one line per trajectory, a dashed zero line on each (below it: outside
    the support polygon, or no energy to tip).
    """
    trajs = _check_trajectories(trajectories)
    fig = new_figure(8.0, 6.0)
    ax_ssm, ax_nesm = fig.subplots(2, 1, sharex=True)
    xlabel = "step"
    for i, (label, traj) in enumerate(trajs.items()):
        xs, xlabel = _abscissa(traj, x_axis)
        ax_ssm.plot(xs, traj.ssm, color=f"C{i % 10}", label=label)
        ax_nesm.plot(xs, traj.nesm, color=f"C{i % 10}", label=label)
    for ax in (ax_ssm, ax_nesm):
        zero_line(ax)
        ax.grid(alpha=0.3)
    ax_ssm.set(ylabel="SSM [m]", title="static stability margin along the net force")
    ax_nesm.set(ylabel="NESM [m]", title="normalised energy stability margin", xlabel=xlabel)
    ax_ssm.legend(loc="best", fontsize="small")
    return finish(fig, path)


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
        The wheels (``Robot.wheels``), (n, 3) point contacts in B [m], or a robot.

    Returns
    -------
    (Posture, dict)
        :func:`mm_fac.motion.posture.closed_form` at the trajectory's ``(x, y, heading)``, and
        ``max |exact - closed form|`` per quantity: ``"roll"``, ``"pitch"`` [rad], ``"z"`` [m].
    """
    traj = check_trajectory(trajectory)
    offsets = getattr(robot_wheel_offsets, "wheels", robot_wheel_offsets)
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
        The wheels (``Robot.wheels``), (n, 3) point contacts in B [m], or a robot.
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
    fig = new_figure(8.0, 8.0)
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
    return finish(fig, path)


# ---------------------------------------------------------------------------- Figs. 10-11
def plot_wheel_forces(
    trajectory: Trajectory,
    rho: float | None = None,
    path: PathLike | None = None,
    *,
    x_axis: str = "step",
    wheel_names: Sequence[str] | None = None,
) -> Figure:
    """Permanent contact ``N_i > 0`` and no-slip ``|T_i| - rho N_i <= 0`` along a trajectory.

    Figs. 10-11 (eq. 33). For the ``lateral`` and ``cwc`` contact models a third panel shows
    the friction pyramid ``|T_i| + |L_i| - rho N_i <= 0`` (``cwc``: of the least-norm
    distribution within the pyramids that the trajectory recorded).

    Parameters
    ----------
    trajectory
        Recorded trajectory.
    rho
        Friction coefficient [-]; default ``metadata["contact"]["rho"]``.
    path
        Where to save the PNG.
    x_axis
        ``"step"`` or ``"time"``.
    wheel_names
        One per force column; default the wheel names of the robot the trajectory's metadata
        rebuilds (:attr:`Trajectory.info`).

    Returns
    -------
    matplotlib.figure.Figure
        Two (paper model) or three (lateral, cwc) axes, one line per wheel labelled with its
        name (``"front left"``, ...), a dashed zero line on each.
    """
    traj = check_trajectory(trajectory)
    model = _metadata(traj, "contact", "name")
    if rho is None:
        rho = _metadata(traj, "contact", "rho")
    rho = check_rho(rho)
    labels = _wheel_labels(traj, wheel_names)
    xs, xlabel = _abscissa(traj, x_axis)
    normal, traction, lateral = traj.normal, traj.traction, traj.lateral
    panels = [(normal, "N_i [N]", "permanent contact: N_i > 0"),
              (np.abs(traction) - rho * normal, "|T_i| - rho N_i [N]",
               f"no slip: |T_i| - rho N_i <= 0 (rho = {rho:g})")]
    if model != "paper":
        panels.append((np.abs(traction) + np.abs(lateral) - rho * normal,
                       "|T_i| + |L_i| - rho N_i [N]", "friction pyramid: |T_i| + |L_i| <= rho N_i"))
    fig = new_figure(8.0, 2.8 * len(panels) + 0.4)
    axes = fig.subplots(len(panels), 1, sharex=True)
    for ax, (values, ylabel, title) in zip(axes, panels, strict=True):
        for i, wheel in enumerate(labels):
            ax.plot(xs, values[:, i], color=f"C{i}", label=wheel)
        zero_line(ax)
        ax.set(ylabel=ylabel, title=title)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="small", ncols=2)
    axes[-1].set_xlabel(xlabel)
    fig.suptitle(f"wheel forces ({model} contact model)")
    return finish(fig, path)


def _wheel_labels(trajectory: Trajectory, wheel_names: Sequence[str] | None) -> list[str]:
    """Legend labels of the force columns: ``wheel_names`` or the trajectory's robot's."""
    names = (trajectory.info.load_robot().wheels.names if wheel_names is None
             else tuple(wheel_names))
    if len(names) != trajectory.normal.shape[1]:
        raise InputError(f"{len(names)} wheel names for {trajectory.normal.shape[1]} force "
                         f"columns: {list(names)}")
    return [name.replace("_", " ") for name in names]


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
    traj = check_trajectory(trajectory)
    n_arm = traj.arm_angles.shape[1]
    if n_arm == 0:
        raise InputError("trajectory has no arm (arm_angles has 0 columns): nothing to plot")
    names = [f"phi{j + 1}" for j in range(n_arm)] if joint_names is None else list(joint_names)
    if len(names) != n_arm:
        raise InputError(f"joint_names has {len(names)} names for {n_arm} arm joints")
    xs, xlabel = _abscissa(traj, x_axis)
    fig = new_figure(8.0, 4.0)
    ax = fig.add_subplot()
    for j, name in enumerate(names):
        ax.plot(xs, np.degrees(traj.arm_angles[:, j]), color=f"C{j}", label=name)
    ax.set(xlabel=xlabel, ylabel="joint angle [deg]", title="arm joint angles")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return finish(fig, path)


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
    fig = new_figure(8.0, 4.5)
    ax = fig.add_subplot()
    for i, (label, arr) in enumerate(curves.items()):
        ax.plot(np.arange(arr.size), arr, color=f"C{i % 10}", label=label)
    zero_line(ax)
    kept = sum(bool(np.all(arr > 0)) for arr in curves.values())
    ax.set(xlabel="step", ylabel="FAC / flat-ground FAC",
           title=f"locked arm: {kept} of {len(curves)} configurations keep FAC > 0 throughout")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return finish(fig, path)
