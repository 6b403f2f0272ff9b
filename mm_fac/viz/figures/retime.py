"""Figure of a re-timing: ``sd(s)`` against its limits, and the constraint margins along ``s``.

Top: the re-timed ``sd(s)``, the maximum velocity curve (largest ``sd`` for which some
``sdd`` satisfies every row at that ``s``), the planned timing's ``sd`` and, if checked, the
TOPP-RA profile. Bottom: the stability slack per wheel, ``min`` over that wheel's rows of
``-(a sdd + b sd^2 + c)`` [N] (zero where a wheel's contact or friction limit binds).
"""

from __future__ import annotations

import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mm_fac.files import atomic_open  # noqa: E402
from mm_fac.timescaling import X_MAX, RetimeResult, max_velocity_curve  # noqa: E402


def wheel_slack(result: RetimeResult) -> dict[str, np.ndarray]:
    """Per wheel, the least stability slack along the grid [N] (rows named ``"wheel: ..."``)."""
    problem = result.problem
    slack = -problem.values(result.solution.x)
    out: dict[str, list[int]] = {}
    for j, name in enumerate(problem.names):
        if ":" in name:
            out.setdefault(name.split(":")[0], []).append(j)
    return {wheel: np.min(slack[:, cols], axis=1) for wheel, cols in out.items()}


def plot_retime(result: RetimeResult, path: str | os.PathLike[str]) -> pathlib.Path:
    """Draw the re-timing figure to ``path`` (PNG) and return the path."""
    problem = result.problem
    s = problem.gridpoints
    mvc = max_velocity_curve(problem)
    mvc_sd = np.sqrt(np.where(np.isfinite(mvc) & (mvc < 0.5 * X_MAX), mvc, np.nan))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    top.plot(s, mvc_sd, color="0.5", lw=1.5, label="maximum velocity curve")
    top.plot(s, result.solution.sd, color="C0", lw=2,
             label=f"re-timed ({result.solution.duration:.3f} s)")
    if result.toppra is not None:
        top.plot(s, result.toppra.sd, "--", color="C1",
                 label=f"TOPP-RA ({result.toppra.duration:.3f} s)")
    top.plot(result.planned_s, result.planned_sd, ":", color="C2",
             label=f"planned ({result.original_duration:.3f} s)")
    top.set_ylabel("path speed sd [1/s]" if result.trajectory.metadata.get(
        "timescaling", {}).get("parameter") == "time" else "path speed sd [m/s of s]")
    top.set_ylim(bottom=0)
    top.legend(loc="best", fontsize=8)
    tight = result.tightest()
    top.set_title(f"tightest: {tight['name']} ({tight['count']} of {len(s)} grid points)",
                  fontsize=9)
    for wheel, values in wheel_slack(result).items():
        bottom.plot(s, values, label=wheel)
    bottom.axhline(0.0, color="k", lw=0.8)
    bottom.set_ylabel("stability slack [N]")
    bottom.set_xlabel("path parameter s")
    bottom.legend(loc="best", fontsize=8)
    fig.tight_layout()
    target = pathlib.Path(path)
    with atomic_open(target, "wb") as stream:
        fig.savefig(stream, dpi=110, format=target.suffix[1:].lower() or "png")
    plt.close(fig)
    return target
