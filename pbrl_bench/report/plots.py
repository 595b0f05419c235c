"""Return-vs-N_p curves (paper Fig. 1 form) drawn with matplotlib to PNG."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pbrl_bench.api.references import REFERENCE_ROWS
from pbrl_bench.experiment.config import file_name
from pbrl_bench.report.leaderboard import Z_95, with_settings

_REFERENCE_STYLE = {"pi-star": ("black", "-"), "pi-star-offline": ("dimgray", "--"), "random": ("silver", ":"),
                    "pessimism-only": ("tan", "-."), "zero-reward": ("rosybrown", (0, (1, 3)))}


def _save(fig, path: Path, suffix: str) -> Path:
    """Write ``fig`` to ``<path>-<suffix>.png`` and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = path.with_name(f"{path.name}-{file_name(suffix)}.png")
    fig.savefig(out)
    plt.close(fig)
    return out


def _band(curves: pd.DataFrame) -> pd.DataFrame:
    """Mean score and 95% half-width per n_prefs over seeds."""
    grouped = curves.groupby("n_prefs")["score"]
    stats = grouped.agg(["mean", "std", "count"]).reset_index()
    stats["half"] = Z_95 * stats["std"].fillna(0.0) / np.sqrt(stats["count"])
    return stats


def plot_curves(curves: pd.DataFrame, path: Path, title: str = "") -> list[Path]:
    """One PNG per (env, dataset) at ``path`` with the suffix ``-<env>-<dataset>.png``.

    Online strategies are drawn dashed; reference rows are horizontal lines. Strategies run
    under several labellers or settings get one panel per (labeller, setting), with the
    references of that setting (a strategy keeps its colour).
    Returns the written paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[Path] = []
    curves = with_settings(curves)
    for (env, dataset), group in curves.groupby(["env", "dataset"], sort=True):
        runs = group[~group["strategy"].isin(REFERENCE_ROWS)]
        pairs = sorted(set(zip(runs["labeller"], runs["setting"])))
        panels: list[tuple[str, str] | None] = [None] if len(pairs) <= 1 else list(pairs)  # 0: references alone
        cols = min(3, len(panels))
        rows = -(-len(panels) // cols)
        size = (6.4, 4.2) if len(panels) == 1 else (4.6 * cols, 3.6 * rows)
        fig, axes = plt.subplots(rows, cols, figsize=size, dpi=120, squeeze=False, sharey=True)
        colours = {name: f"C{i % 10}" for i, name in enumerate(sorted(set(runs["strategy"])))}
        refs = group[group["strategy"].isin(REFERENCE_ROWS)]
        for ax, panel in zip(axes.flat, panels):
            shown, shown_refs = runs, refs
            if panel is not None:
                shown = runs[(runs["labeller"] == panel[0]) & (runs["setting"] == panel[1])]
                shown_refs = refs[refs["ref_setting"].isin(set(shown["ref_setting"]))]
            for (strategy, online), curve in shown.groupby(["strategy", "online"], sort=True):
                stats = _band(curve)
                colour = colours[strategy]
                ax.plot(stats["n_prefs"], stats["mean"], "--" if online else "-",
                        label=f"{strategy} (online)" if online else strategy, color=colour)
                ax.fill_between(
                    stats["n_prefs"], stats["mean"] - stats["half"], stats["mean"] + stats["half"],
                    color=colour, alpha=0.2, linewidth=0,
                )
            for strategy, ref in shown_refs.groupby("strategy"):
                color, style = _REFERENCE_STYLE[strategy]
                ax.axhline(ref["score"].mean(), color=color, linestyle=style, linewidth=1.2, label=strategy)
            ax.set_xlabel("preferences queried $N_p$")
            ax.set_title(title or f"{env} — dataset {dataset}" if panel is None else
                         f"{env}: {panel[0]}" + (f"\n{panel[1]}" if panel[1] else ""),
                         fontsize=None if panel is None else 9)
            ax.grid(alpha=0.3)
        for ax in axes.flat[len(panels):]:
            ax.set_visible(False)
        for ax in axes[:, 0]:
            ax.set_ylabel("normalised return (0 = random, 100 = $\\pi^*$)")
        axes.flat[0].legend(fontsize=7, loc="best")
        written.append(_save(fig, path, f"{env}-{dataset}"))
    return written


def plot_robustness(curves: pd.DataFrame, path: Path, epsilon: float) -> list[Path]:
    """One PNG per (env, dataset, learner) run under several labellers, suffix
    ``-<env>-<dataset>-labellers.png``: per labeller (x) and strategy (marker), left the mean
    ``N_p`` to ``100 − ε`` censored at the budget, right the mean final score, each with its 95%
    interval over seeds (:func:`pbrl_bench.report.leaderboard.robustness`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pbrl_bench.report.leaderboard import robustness

    table = robustness(curves, epsilon)
    written: list[Path] = []
    if table.empty:
        return written
    for (env, dataset, learner), group in table.groupby(["env", "dataset", "learner"], sort=True):
        labellers = sorted(group["labeller"].unique())
        strategies = sorted(group["strategy"].unique())
        x = {name: i for i, name in enumerate(labellers)}
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=120)
        panels = (("np_censored", "np_half", f"$N_p$ to {100 - epsilon:g} (never reached: the budget)"),
                  ("mean_score", "score_half", "final score (0 = random, 100 = $\\pi^*$)"))
        for ax, (mean, half, label) in zip(axes, panels):
            for k, strategy in enumerate(strategies):
                rows = group[group["strategy"] == strategy]
                offset = (k - (len(strategies) - 1) / 2) * 0.12
                ax.errorbar([x[lab] + offset for lab in rows["labeller"]], rows[mean], yerr=rows[half], fmt="o",
                            capsize=3, label=strategy, color=f"C{k}")
            ax.set_xticks(range(len(labellers)), labellers, rotation=30, ha="right", fontsize=8)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.suptitle(f"{env} — dataset {dataset}: robustness to the labeller (learner {learner})")
        written.append(_save(fig, path, f"{env}-{dataset}-labellers"))
    return written


SWEEP_METRICS = {
    "np_to_eps": "$N_p$ to reach 100 − ε",
    "np_to_offline": "$N_p$ to within ε of $\\pi^*_{offline}$",
}


def sweep_points(curves: pd.DataFrame, epsilon: float) -> pd.DataFrame:
    """Per (env, sweep axis, x, strategy, metric): mean, 95% half-width and reached/seeds of
    ``np_to_eps`` and ``np_to_offline`` (see :func:`pbrl_bench.report.leaderboard.per_seed`).

    x comes from the environment's ``dataset_coordinate(variant)`` (datasets it places on
    no sweep, e.g. ``paper``, are left out).
    """
    from pbrl_bench.api import registry
    from pbrl_bench.report.leaderboard import mean_ci, per_seed

    seeds = per_seed(curves, epsilon)
    rows = []
    for (env_name, dataset, strategy), group in seeds.groupby(["env", "dataset", "strategy"]):
        env = registry.environment(env_name)
        coordinate = env.dataset_coordinate(dataset)
        if coordinate is None:
            continue
        for metric in SWEEP_METRICS:
            mean, half = mean_ci(group[metric])
            rows.append({
                "env": env_name, "axis": coordinate[0], "x": coordinate[1], "dataset": dataset,
                "strategy": strategy, "metric": metric, "np_mean": mean, "np_half": half,
                "reached": int(group[metric].notna().sum()), "seeds": len(group),
                "budget": int(group["budget"].max()),
            })
    return pd.DataFrame(rows)


def plot_sweeps(curves: pd.DataFrame, path: Path, epsilon: float) -> list[Path]:
    """One PNG per (env, sweep axis), paper Fig. 3 form: left, N_p to reach 100 − ε; right,
    N_p to come within ε of ``pi-star-offline``; both against the dataset coordinate.

    Points where at most half of the seeds reached the target are drawn as ✗ at the budget;
    an infinite coordinate (no coverage of π*) is drawn at twice the largest finite one.
    """
    points = sweep_points(curves, epsilon)
    if points.empty:
        return []

    def draw(ax: Any, line: pd.DataFrame, strategy: str) -> None:
        ok = line["reached"] * 2 > line["seeds"]
        (handle,) = ax.plot(line.loc[ok, "x"], line.loc[ok, "np_mean"], "o-", label=strategy)
        ax.fill_between(line.loc[ok, "x"], (line["np_mean"] - line["np_half"])[ok],
                        (line["np_mean"] + line["np_half"])[ok], color=handle.get_color(), alpha=0.2, linewidth=0)
        ax.plot(line.loc[~ok, "x"], line.loc[~ok, "budget"], "x", color=handle.get_color(), markersize=9,
                markeredgewidth=2, label=f"{strategy}: not reached")

    panels = {metric: f"{label} (ε = {epsilon:g})" for metric, label in SWEEP_METRICS.items()}
    return _per_axis(points, panels, draw, path, "preferences queried $N_p$ (✗: not reached within the budget)",
                     "preferences needed", "")


def _per_axis(points: pd.DataFrame, panels: dict[str, str], draw: Callable[[Any, pd.DataFrame, str], None],
              path: Path, ylabel: str, what: str, suffix: str) -> list[Path]:
    """One PNG per (env, sweep axis) of ``points`` (columns env, axis, x, strategy, metric and what
    ``draw`` reads): a panel per ``panels`` item (metric -> title), in which ``draw(ax, line,
    strategy)`` draws each strategy's points sorted by x, an infinite x at twice the largest finite
    one (marked ∞)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[Path] = []
    if points.empty:  # nothing recorded on any dataset axis
        return written
    for (env, axis), group in points.groupby(["env", "axis"], sort=True):
        fig, axes = plt.subplots(1, len(panels), figsize=(10, 4.2), dpi=120, sharey=True)
        finite = np.isfinite(group["x"])
        x_inf = group.loc[finite, "x"].max() * 2 if finite.any() else 1.0
        for ax, (metric, title) in zip(axes, panels.items()):
            for strategy, line in group[group["metric"] == metric].groupby("strategy", sort=True):
                draw(ax, line.assign(x=line["x"].where(np.isfinite(line["x"]), x_inf)).sort_values("x"), strategy)
            ax.set_xscale("log")
            if not finite.all():
                ax.annotate("∞", (x_inf, 0), xytext=(0, -14), textcoords="offset points", ha="center",
                            xycoords=("data", "axes fraction"))
            ax.set_xlabel(axis)
            ax.set_title(title, fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        axes[0].set_ylabel(ylabel)
        fig.suptitle(f"{env}: {what} vs {axis}")
        written.append(_save(fig, path, f"{env}-{axis.replace(' ', '-')}{suffix}"))
    return written


ACCURACY_AT = 10
"""The ``N_p`` the models' accuracies are plotted at (paper Fig. 6: after 10 preferences)."""


def plot_accuracies(curves: pd.DataFrame, path: Path) -> list[Path]:
    """One PNG per (env, sweep axis) whose curves record the models' accuracies, paper Fig. 6
    form: the transition (left) and preference (right) model's accuracy at the last checkpoint
    with ``N_p ≤`` :data:`ACCURACY_AT` (``COLUMN@N`` of the scoreboard), mean and 95% CI over
    the seeds, against the dataset coordinate (an infinite one drawn at twice the largest
    finite one)."""
    from pbrl_bench.api import registry
    from pbrl_bench.report.leaderboard import mean_ci, per_seed

    measures = {f"transition_accuracy@{ACCURACY_AT}": "transition model",
                f"preference_accuracy@{ACCURACY_AT}": "preference model"}
    seeds = per_seed(curves, 0.0, at=tuple(measures))
    if seeds.empty or seeds[list(measures)].isna().all().all():
        return []
    rows = []
    for (env_name, dataset, strategy), group in seeds.groupby(["env", "dataset", "strategy"]):
        coordinate = registry.environment(env_name).dataset_coordinate(dataset)
        if coordinate is not None and group[list(measures)].notna().any().any():
            rows += [{"env": env_name, "axis": coordinate[0], "x": coordinate[1], "strategy": strategy,
                      "metric": m, **dict(zip(("mean", "half"), mean_ci(group[m].dropna())))} for m in measures]

    def draw(ax: Any, line: pd.DataFrame, strategy: str) -> None:
        (handle,) = ax.plot(line["x"], line["mean"], "o-", label=strategy)
        ax.fill_between(line["x"], line["mean"] - line["half"], line["mean"] + line["half"],
                        color=handle.get_color(), alpha=0.2, linewidth=0)

    panels = {m: f"{label} accuracy, last checkpoint at $N_p \\leq$ {ACCURACY_AT}"
              for m, label in measures.items()}
    return _per_axis(pd.DataFrame(rows), panels, draw, path, "accuracy (%)", "model accuracy", "-accuracy")
