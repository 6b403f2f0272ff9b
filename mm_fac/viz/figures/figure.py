"""Shared helpers of the figure modules: Agg figures, PNG output at :data:`DPI`, input checks."""

from __future__ import annotations

import math
import os
import pathlib

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mm_fac.errors import InputError
from mm_fac.files import atomic_open
from mm_fac.trajectory import Trajectory

DPI = 120
"""Resolution of saved PNGs [dots per inch]; a figure of ``w x h`` inches is ``120 w x 120 h``
pixels."""

PathLike = str | os.PathLike[str]


def new_figure(width: float, height: float) -> Figure:
    """A figure of ``width x height`` inches on its own Agg canvas."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def finish(fig: Figure, path: PathLike | None) -> Figure:
    """Save ``fig`` as a PNG at ``path`` (parent folders created, atomically) if given."""
    if path is not None:
        with atomic_open(pathlib.Path(path), "wb") as stream:
            fig.savefig(stream, dpi=DPI, format="png")
    return fig


def check_trajectory(trajectory: object, name: str = "trajectory") -> Trajectory:
    """``trajectory`` if it is a :class:`Trajectory` with states, else an InputError naming it."""
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"{name} must be a Trajectory, got {type(trajectory).__name__}")
    if trajectory.n_states == 0:
        raise InputError(f"{name} has no states")
    return trajectory


def check_rho(rho: object) -> float:
    """``rho`` as a float if it is a positive finite friction coefficient, else an InputError."""
    try:
        value = float(rho)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(rho, bool) or not (math.isfinite(value) and value > 0):
        raise InputError(f"rho must be a positive friction coefficient, got {rho!r}")
    return value


def zero_line(ax: Axes) -> None:
    """A dashed grey line at 0 on ``ax`` (left out of the legend)."""
    ax.axhline(0.0, color="0.3", linewidth=0.8, linestyle="--", label="_zero")
