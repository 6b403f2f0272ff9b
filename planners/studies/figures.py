"""Figures of a study (``mm-fac study --out DIR``): statistics over many plans.

Each function takes the study's rows (one dict per plan, the columns of
``planners.studies.results.ROW_COLUMNS``: ``label``, ``status``, ``min_normalized_fac``,
``mean_normalized_fac``, ``planning_seconds``, ``contact_model``, ``arm``, ``planner``, ``pair``,
``terrain``), builds an Agg figure, saves it as a PNG when given ``path`` and returns it.
Rows with status ``error`` (failed jobs) are left out of the distributions and counted as not
reached.

- :func:`plot_reach_rates` -- share of pairs reached per label (planner, model, arm),
- :func:`plot_distribution` -- a column's distribution per label (box and points),
- :func:`plot_arm_variants` -- the locked-arm comparison over many pairs (Fig. 14c as a
  statistic): least and mean normalised FAC of every arm variant's plan, and per pair the
  difference to the free arm's.
- :func:`plot_metrics_compared` -- the node metrics against each other (FAC, the margins,
  distance): per terrain, the reach rate and the least normalised FAC of each metric's plans,
  one colour per planner (the ``metrics_compared`` study).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from mm_fac.errors import InputError
from mm_fac.viz.figures.figure import PathLike, finish, new_figure

Rows = Sequence[Mapping[str, Any]]


def _labels(rows: Rows) -> list[str]:
    if not rows:
        raise InputError("a study figure needs at least one row")
    return list(dict.fromkeys(str(r["label"]) for r in rows))


def _values(rows: Rows, label: str, key: str) -> np.ndarray:
    return np.array([float(r[key]) for r in rows if r["label"] == label
                     and r.get("status") != "error" and r.get(key) is not None], float)


def plot_reach_rates(rows: Rows, path: PathLike | None = None) -> Figure:
    """Share of each label's pairs that reached the goal, with the counts."""
    labels = _labels(rows)
    shares, texts = [], []
    for label in labels:
        mine = [r for r in rows if r["label"] == label]
        reached = sum(r.get("status") == "reached" for r in mine)
        shares.append(reached / len(mine))
        texts.append(f"{reached}/{len(mine)}")
    fig = new_figure(7.0, 1.2 + 0.38 * len(labels))
    ax = fig.add_subplot()
    models = sorted({str(r.get("contact_model")) for r in rows})
    colours = {m: f"C{k}" for k, m in enumerate(models)}
    model_of = {str(r["label"]): str(r.get("contact_model")) for r in rows}
    y = np.arange(len(labels))[::-1]
    ax.barh(y, shares, color=[colours[model_of[label]] for label in labels])
    for yk, share, text in zip(y, shares, texts, strict=True):
        ax.text(min(share, 1.0) + 0.01, yk, text, va="center", fontsize=8)
    ax.set_yticks(y, labels)
    ax.set_xlim(0, 1.12)
    ax.set_xlabel("pairs reached (share)")
    if len(models) > 1:
        handles = [ax.bar(0, 0, color=colours[m], label=m) for m in models]
        ax.legend(handles=handles, title="contact model", fontsize=8, loc="lower right")
    ax.set_title("reach rate per planner")
    return finish(fig, path)


def box_and_points(ax: Any, data: Sequence[np.ndarray], y: np.ndarray) -> None:
    """A horizontal box (no fliers) at each ``y`` of non-empty ``data``, each value a point.

    The points are jittered by a seeded ``+-0.15`` so that equal values stay visible.
    """
    shown = [(yk, d) for yk, d in zip(y, data, strict=True) if d.size]
    if shown:
        ax.boxplot([d for _, d in shown], positions=[yk for yk, _ in shown],
                   orientation="horizontal", widths=0.5, showfliers=False)
    rng = np.random.default_rng(0)
    for yk, d in zip(y, data, strict=True):
        ax.plot(d, yk + rng.uniform(-0.15, 0.15, d.size), ".", color="C0", alpha=0.6,
                markersize=4)


def plot_distribution(rows: Rows, key: str, xlabel: str, path: PathLike | None = None,
                      log: bool = False) -> Figure:
    """Box plot and points of column ``key`` per label (finished plans only)."""
    labels = _labels(rows)
    data = [_values(rows, label, key) for label in labels]
    fig = new_figure(7.0, 1.2 + 0.42 * len(labels))
    ax = fig.add_subplot()
    y = np.arange(len(labels))[::-1]
    box_and_points(ax, data, y)
    ax.set_yticks(y, labels)
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    return finish(fig, path)


def plot_arm_variants(rows: Rows, arm_labels: Mapping[str, str],
                      path: PathLike | None = None) -> Figure:
    """The arm variants against each other over every pair (the paper's Fig. 14c, many pairs).

    Left: the least normalised FAC of each variant's plan per pair (box and points), with
    its reach rate. Right: per pair, that least FAC minus the free arm's on the same pair and
    planner (only with a ``free`` variant and pairs both reached). ``arm_labels``: arm spec ->
    name (e.g. ``locked:0,45`` -> ``locked forward``).
    """
    arms = list(dict.fromkeys(str(r["arm"]) for r in rows))
    if len(arms) < 2:
        raise InputError("the arm comparison needs at least two arm variants in the rows")
    has_free = "free" in arms
    fig = new_figure(11.0 if has_free else 6.0, 1.4 + 0.45 * len(arms))
    axes = fig.subplots(1, 2 if has_free else 1, squeeze=False)[0]
    y = np.arange(len(arms))[::-1]
    names = []
    for yk, arm in zip(y, arms, strict=True):
        mine = [r for r in rows if r["arm"] == arm]
        least = np.array([r["min_normalized_fac"] for r in mine if r.get("status") != "error"
                          and r.get("min_normalized_fac") is not None], float)
        reached = sum(r.get("status") == "reached" for r in mine)
        names.append(f"{arm_labels.get(arm, arm)}\n{reached}/{len(mine)} reached")
        if least.size:
            axes[0].boxplot([least], positions=[yk], orientation="horizontal", widths=0.5,
                            showfliers=False)
            axes[0].plot(least, np.full(least.size, yk), ".", color="C0", alpha=0.6)
    axes[0].set_yticks(y, names, fontsize=8)
    axes[0].set_xlabel("least normalised FAC along the plan")
    axes[0].set_title("every arm variant's plan")
    if has_free:
        free = {(r.get("terrain"), r["pair"], r["planner"], r.get("contact_model")):
                r["min_normalized_fac"] for r in rows
                if r["arm"] == "free" and r.get("status") == "reached"}
        for yk, arm in zip(y, arms, strict=True):
            diffs = np.array([r["min_normalized_fac"] - free[key] for r in rows
                              if r["arm"] == arm and r.get("status") == "reached"
                              and (key := (r.get("terrain"), r["pair"], r["planner"],
                                           r.get("contact_model"))) in free], float)
            if arm != "free" and diffs.size:
                axes[1].boxplot([diffs], positions=[yk], orientation="horizontal", widths=0.5,
                                showfliers=False)
                axes[1].plot(diffs, np.full(diffs.size, yk), ".", color="C1", alpha=0.6)
                axes[1].text(1.01, yk, f"{np.mean(diffs < 0):.0%} below", va="center",
                             fontsize=8, transform=axes[1].get_yaxis_transform())
        if not axes[1].lines:
            axes[1].text(0.5, 0.5, "no pair reached by the free arm and another variant",
                         ha="center", va="center", transform=axes[1].transAxes)
        axes[1].axvline(0.0, color="0.3", linewidth=0.8, linestyle="--")
        axes[1].set_yticks(y, [arm_labels.get(a, a) for a in arms], fontsize=8)
        axes[1].set_xlabel("least normalised FAC minus the free arm's (pairs both reached)")
        axes[1].set_title("against the free arm")
    return finish(fig, path)


def plot_metrics_compared(rows: Rows, path: PathLike | None = None) -> Figure:
    """Reach rate and least normalised FAC per node metric, a row of panels per terrain.

    Left: the share of pairs each metric's plans reached, one bar per planner (and contact
    model and arm where the rows hold several), with the counts. Right: the least normalised
    FAC along each plan (box and points; failed jobs left out), the paper's Fig. 8 question
    over many pairs: does planning for a margin keep FAC above 0?
    """
    metrics = list(dict.fromkeys(str(r["metric"]) for r in rows))
    if len(metrics) < 2:
        raise InputError("the metric comparison needs at least two metrics in the rows")
    terrains = list(dict.fromkeys(str(r.get("terrain")) for r in rows))

    def group(r: Mapping[str, Any]) -> tuple[str, str, str]:
        return str(r["planner"]), str(r.get("contact_model")), str(r.get("arm"))

    groups = list(dict.fromkeys(group(r) for r in rows))
    varying = [k for k in range(3) if len({g[k] for g in groups}) > 1] or [0]
    names = {g: " ".join(g[k] for k in varying) for g in groups}
    fig = new_figure(11.0, 0.6 + len(terrains) * (0.9 + 0.42 * len(metrics)))
    axes = fig.subplots(len(terrains), 2, squeeze=False)
    y = np.arange(len(metrics))[::-1].astype(float)
    height = 0.8 / len(groups)
    rng = np.random.default_rng(0)
    labelled: set[tuple[str, str, str]] = set()
    for t, terrain in enumerate(terrains):
        reach_ax, fac_ax = axes[t]
        for k, key in enumerate(groups):
            offset = (k - (len(groups) - 1) / 2) * height
            colour = f"C{k % 10}"
            for yk, metric in zip(y, metrics, strict=True):
                mine = [r for r in rows if str(r.get("terrain")) == terrain
                        and r["metric"] == metric and group(r) == key]
                if not mine:
                    continue
                reached = sum(r.get("status") == "reached" for r in mine)
                reach_ax.barh(yk - offset, reached / len(mine), height * 0.9, color=colour,
                              label=None if key in labelled else names[key])
                labelled.add(key)
                reach_ax.text(reached / len(mine) + 0.01, yk - offset, f"{reached}/{len(mine)}",
                              va="center", fontsize=7)
                least = np.array([r["min_normalized_fac"] for r in mine
                                  if r.get("status") != "error"
                                  and r.get("min_normalized_fac") is not None], float)
                if least.size:
                    fac_ax.boxplot([least], positions=[yk - offset], widths=height * 0.8,
                                   orientation="horizontal", showfliers=False,
                                   medianprops={"color": colour})
                    fac_ax.plot(least, yk - offset + rng.uniform(-0.3, 0.3, least.size) * height,
                                ".", color=colour, alpha=0.6, markersize=4)
        for ax in (reach_ax, fac_ax):
            ax.set_yticks(y, metrics)
        reach_ax.set_xlim(0, 1.15)
        reach_ax.set_title(f"reach rate on {terrain}", fontsize=9)
        fac_ax.axvline(0.0, color="0.3", linewidth=0.8, linestyle="--")
        fac_ax.set_title("least normalised FAC along each plan", fontsize=9)
        if t == len(terrains) - 1:
            reach_ax.set_xlabel("pairs reached (share)")
            fac_ax.set_xlabel("least normalised FAC (0: a state with no feasible acceleration)")
    if len(groups) > 1:
        handles, labels = [], []
        for ax in axes[:, 0]:
            for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
                handles.append(handle)
                labels.append(label)
        axes[0][0].legend(handles, labels, fontsize=8, loc="lower right")
    return finish(fig, path)


__all__ = ["box_and_points", "plot_arm_variants", "plot_distribution", "plot_metrics_compared",
           "plot_reach_rates"]
