"""Aggregates across environments, as Agarwal et al. (2021, "Deep RL at the edge of the statistical
precipice") define them: the interquartile mean (IQM) of normalised scores with stratified-bootstrap
CIs, performance profiles, and the probability of improvement.

A *task* is one (env, dataset, learner, setting); a *run* is one seed of a strategy on a task, scored
by its final score at the budget (0–100, ``per_seed``'s ``final_score``). Aggregates are taken per
labeller over the tasks each strategy ran. The bootstrap is stratified: each draw resamples the runs
of every task with replacement, within that task, so every draw holds each task's run count.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pbrl_bench.report import scoreboard
from pbrl_bench.report.leaderboard import per_seed

TASK = ["env", "dataset", "learner", "setting"]
"""What a task (a stratum of the bootstrap) is."""
DRAWS = 2000
"""Stratified-bootstrap draws of each CI."""
TAUS = np.linspace(0.0, 100.0, 101)
"""Score thresholds τ of the performance profiles (0–100)."""


def iqm(scores: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean along ``axis``: the mean of the middle values once ``⌊n/4⌋`` are cut from
    each end of the ``n`` sorted ones (``scipy.stats.trim_mean(·, 0.25)``). ``scores``: (..., n)."""
    ordered = np.sort(np.asarray(scores, dtype=float), axis=axis)
    n = ordered.shape[axis]
    cut = n // 4
    return np.take(ordered, np.arange(cut, n - cut), axis=axis).mean(axis=axis)


def resample(tasks: list[np.ndarray], draws: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Stratified bootstrap: per task (runs,), its runs drawn with replacement, (draws, runs)."""
    return [runs[rng.integers(0, len(runs), size=(draws, len(runs)))] for runs in tasks]


def _ci(point: float, draws: np.ndarray) -> tuple[float, float, float]:
    low, high = np.percentile(draws, [2.5, 97.5])
    return float(point), float(low), float(high)


def iqm_ci(tasks: list[np.ndarray], rng: np.random.Generator, draws: int = DRAWS) -> tuple[float, float, float]:
    """IQM of every run of ``tasks`` (each (runs,)) pooled, and its 95% stratified-bootstrap CI."""
    pooled = np.concatenate(resample(tasks, draws, rng), axis=1)
    return _ci(float(iqm(np.concatenate(tasks))), iqm(pooled, axis=1))


def profile(tasks: list[np.ndarray], taus: np.ndarray = TAUS) -> np.ndarray:
    """Performance profile (len(taus),): per τ, the fraction of a task's runs scoring above τ,
    averaged over ``tasks`` (each (runs,); equal to the fraction of all runs when tasks have equal
    run counts)."""
    return np.mean([(runs[:, None] > taus[None, :]).mean(axis=0) for runs in tasks], axis=0)


def profile_band(tasks: list[np.ndarray], rng: np.random.Generator, taus: np.ndarray = TAUS,
                 draws: int = DRAWS) -> tuple[np.ndarray, np.ndarray]:
    """95% stratified-bootstrap band (low, high), each (len(taus),), of :func:`profile`."""
    fractions = np.mean([(sample[:, :, None] > taus).mean(axis=1) for sample in resample(tasks, draws, rng)],
                        axis=0)
    low, high = np.percentile(fractions, [2.5, 97.5], axis=0)
    return low, high


def _beats(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mann–Whitney ``P(X > Y) + ½·P(X = Y)`` over all pairs of the last axes: x (..., n), y (..., m)."""
    x, y = x[..., :, None], y[..., None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1))


def improvement(x_tasks: list[np.ndarray], y_tasks: list[np.ndarray]) -> float:
    """Probability of improvement of X over Y: per task, the chance that a random run of X scores
    above a random run of Y (ties count half), averaged over the tasks (``x_tasks[i]`` and
    ``y_tasks[i]``: the runs of task i)."""
    return float(np.mean([_beats(x, y) for x, y in zip(x_tasks, y_tasks)]))


def improvement_ci(x_tasks: list[np.ndarray], y_tasks: list[np.ndarray], rng: np.random.Generator,
                   draws: int = DRAWS) -> tuple[float, float, float]:
    """:func:`improvement` and its 95% stratified-bootstrap CI (X's and Y's runs of each task
    resampled independently)."""
    sampled = np.mean([_beats(x, y) for x, y in zip(resample(x_tasks, draws, rng), resample(y_tasks, draws, rng))],
                      axis=0)
    return _ci(improvement(x_tasks, y_tasks), sampled)


def runs(curves: pd.DataFrame) -> pd.DataFrame:
    """One row per run: labeller, strategy, online, task (``env/dataset/learner[/setting]``), seed
    and ``score``, its final score at the budget."""
    seeds = per_seed(curves, 20.0)
    if seeds.empty:
        return pd.DataFrame(columns=["labeller", "strategy", "online", "task", "seed", "score"])
    task = seeds[TASK].astype(str).agg("/".join, axis=1).str.rstrip("/")
    return seeds.assign(task=task, score=seeds["final_score"])[["labeller", "strategy", "online", "task", "seed",
                                                                "score"]]


def _by_task(group: pd.DataFrame, tasks: list[str]) -> list[np.ndarray]:
    return [group.loc[group["task"] == t, "score"].to_numpy(dtype=float) for t in tasks]


def iqm_table(curves: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Per (labeller, strategy): the tasks and runs it has, the IQM of its final scores and the
    95% stratified-bootstrap CI (``low``, ``high``), best IQM first within a labeller."""
    rows = []
    for (labeller, strategy), group in runs(curves).groupby(["labeller", "strategy"], sort=True):
        tasks = sorted(group["task"].unique())
        mean, low, high = iqm_ci(_by_task(group, tasks), np.random.default_rng(seed))
        rows.append(dict(labeller=labeller, strategy=strategy, online=bool(group["online"].iloc[0]),
                         tasks=len(tasks), runs=len(group), iqm=mean, low=low, high=high))
    table = pd.DataFrame(rows)
    return table if table.empty else table.sort_values(["labeller", "iqm"], ascending=[True, False],
                                                       ignore_index=True)


def improvement_table(curves: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Per labeller and ordered pair (X, Y) of strategies: over the tasks both ran, ``p`` =
    P(X > Y) with its 95% stratified-bootstrap CI; ``task`` names one task, or ``all`` for the
    average over them (one row per task, then the ``all`` row)."""
    rows = []
    for labeller, group in runs(curves).groupby("labeller", sort=True):
        names = sorted(group["strategy"].unique())
        for x in names:
            for y in names:
                if x == y:
                    continue
                xs, ys = group[group["strategy"] == x], group[group["strategy"] == y]
                tasks = sorted(set(xs["task"]) & set(ys["task"]))
                if not tasks:
                    continue
                for name, chosen in [*((t, [t]) for t in tasks), ("all", tasks)]:
                    p, low, high = improvement_ci(_by_task(xs, chosen), _by_task(ys, chosen),
                                                  np.random.default_rng(seed))
                    rows.append(dict(labeller=labeller, x=x, y=y, task=name, tasks=len(chosen), p=p, low=low,
                                     high=high))
    return pd.DataFrame(rows, columns=["labeller", "x", "y", "task", "tasks", "p", "low", "high"])


def profile_table(curves: pd.DataFrame, seed: int = 0, taus: np.ndarray = TAUS) -> pd.DataFrame:
    """Per (labeller, strategy, τ): the performance profile ``fraction`` and its 95% band."""
    frames = []
    for (labeller, strategy), group in runs(curves).groupby(["labeller", "strategy"], sort=True):
        tasks = _by_task(group, sorted(group["task"].unique()))
        low, high = profile_band(tasks, np.random.default_rng(seed), taus)
        frames.append(pd.DataFrame(dict(labeller=labeller, strategy=strategy, tau=taus,
                                        fraction=profile(tasks, taus), low=low, high=high)))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def to_markdown(curves: pd.DataFrame, seed: int = 0) -> str:
    """The aggregates section of a board: per labeller, each strategy's IQM with its CI, and the
    probability of improvement of each strategy over each other, averaged over the tasks both ran
    (empty when the curves hold no strategy run)."""
    table = iqm_table(curves, seed)
    if table.empty:
        return ""
    better = improvement_table(curves, seed)
    lines = ["## Aggregates across tasks", "",
             "A task is one (environment, dataset, learner, setting); a run is one seed, scored by its final "
             "score (0–100) at the budget. IQM: the mean of the middle half of a strategy's runs pooled over "
             "its tasks; P(X > Y): the chance that a random run of X scores above a random run of Y on the "
             "same task (ties count half), averaged over the tasks both ran. Each with its 95% stratified-"
             f"bootstrap CI ({DRAWS} draws, runs resampled within each task); Agarwal et al. (2021).", ""]
    for labeller, group in table.groupby("labeller", sort=True):
        names = group["strategy"].tolist()
        lines += [f"**Labeller `{labeller}`**", "", "| strategy | tasks | runs | IQM [95% CI] |"
                  + "".join(f" P(· > {y}) |" for y in names), "|---|---|---|---|" + "---|" * len(names)]
        overall = better[(better["labeller"] == labeller) & (better["task"] == "all")]
        cell = {(r.x, r.y): f"{r.p:.2f} [{r.low:.2f}, {r.high:.2f}]" for r in overall.itertuples()}
        for row in group.itertuples():
            name = f"{row.strategy} *(online)*" if row.online else row.strategy
            lines.append(f"| {name} | {row.tasks} | {row.runs} | {row.iqm:.1f} [{row.low:.1f}, {row.high:.1f}] |"
                         + "".join(f" {cell.get((row.strategy, y), '–')} |" for y in names))
        lines.append("")
    return "\n".join([*lines, ""])


def claim_table(curves: pd.DataFrame, claims: dict[str, Any], epsilon: float = 20.0,
                suite_trials: Callable[[str], set[str]] | None = None, seed: int = 0) -> pd.DataFrame:
    """Per pair [A, B] of each ``ahead`` or ``no_worse`` claim (``scoreboard.load_claims`` form), measure
    and labeller: ``p`` = P(A better than B), with its 95% bootstrap CI, over the seeds each ran on
    the claim's dataset (one task: the runs of each are resampled); better is fewer preferences
    for a count (censored at the budget), a higher score otherwise."""
    at = scoreboard.at_measures(claims["claims"])
    rows = []
    for claim in claims["claims"]:
        if claim["kind"] not in ("ahead", "no_worse"):
            continue
        seeds = scoreboard.claim_seeds(curves, claim, epsilon, at, suite_trials)
        if seeds.empty:
            continue
        seeds = seeds[seeds["dataset"] == claim.get("dataset", "paper")]
        for measure in scoreboard.measures(claim):
            sign = -1.0 if measure in scoreboard.COUNTS else 1.0
            for (labeller, (a, b)) in ((lab, pair) for lab in sorted(seeds["labeller"].unique())
                                        for pair in claim["pairs"]):
                of = seeds[seeds["labeller"] == labeller]
                x, y = (sign * of.loc[of["strategy"] == s, measure].dropna().to_numpy(dtype=float) for s in (a, b))
                if len(x) and len(y):
                    p, low, high = improvement_ci([x], [y], np.random.default_rng(seed))
                    rows.append(dict(section=claim["section"], claim=claim["claim"], measure=measure,
                                     labeller=labeller, a=a, b=b, p=p, low=low, high=high))
    return pd.DataFrame(rows, columns=["section", "claim", "measure", "labeller", "a", "b", "p", "low", "high"])


def claims_markdown(table: pd.DataFrame) -> str:
    """:func:`claim_table` as a markdown section (empty when it has no row)."""
    if table.empty:
        return ""
    lines = ["## Probability of improvement per claim", "",
             "Per pair [A, B] of each *ahead* or *no_worse* claim: P(A better than B), the chance that a random "
             "seed of A does better than a random seed of B on the claim's dataset (fewer preferences for an "
             "`N_p` measure, counted at the budget where never reached; a higher score otherwise; ties count "
             f"half), with its 95% bootstrap CI ({DRAWS} draws). Unpaired, unlike the verdicts above.", "",
             "| section | claim | measure | labeller | A | B | P(A better) [95% CI] |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {r.section} | {r.claim} | `{r.measure}` | {r.labeller} | {r.a} | {r.b} | "
              f"{r.p:.2f} [{r.low:.2f}, {r.high:.2f}] |" for r in table.itertuples(index=False)]
    return "\n".join([*lines, ""])


def plot_profiles(curves: pd.DataFrame, path: Path, seed: int = 0) -> list[Path]:
    """One PNG per labeller, ``<path>-profiles[-<labeller>].png``: each strategy's performance
    profile (fraction of runs scoring above τ, against τ) with its 95% band. Returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pbrl_bench.experiment.config import file_name

    table = profile_table(curves, seed)
    if table.empty:
        return []
    labellers = sorted(table["labeller"].unique())
    written = []
    for labeller in labellers:
        fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
        for i, (strategy, one) in enumerate(table[table["labeller"] == labeller].groupby("strategy", sort=True)):
            ax.plot(one["tau"], one["fraction"], color=f"C{i % 10}", label=strategy)
            ax.fill_between(one["tau"], one["low"], one["high"], color=f"C{i % 10}", alpha=0.2)
        ax.set(xlabel="score τ (final, 0–100)", ylabel="fraction of runs with score > τ", ylim=(-0.02, 1.02),
               title=f"Performance profiles — labeller {labeller}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        suffix = "profiles" if len(labellers) == 1 else f"profiles-{file_name(labeller)}"
        out = path.with_name(f"{path.name}-{suffix}.png")
        fig.savefig(out)
        plt.close(fig)
        written.append(out)
    return written

