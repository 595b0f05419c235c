"""Aggregation of curves into N_p-to-ε leaderboards (paper Table 2 form)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pbrl_bench.api.references import REFERENCE_ROWS
from pbrl_bench.experiment.readings import HARNESS_READINGS, describe, parse

GROUP = ["env", "dataset", "strategy", "labeller", "learner", "setting"]
SETTING_COLUMNS = {
    "lambda_T": "λ_T", "lambda_R": "λ_R", "reward_model": "reward model", "termination": "termination",
    "readings": "readings",
}
"""Curve columns of trial settings a suite may vary (``sensitivity``), and their names in a table."""
Z_95 = 1.96


EXPERIMENT_KEY = ["env", "dataset", "strategy", "labeller", "learner",
                  *(c for c in SETTING_COLUMNS if c != "readings"), "budget"]
"""What makes two trials' curves the same experiment of a board, readings and code aside
(``budget``: the trial's last ``n_prefs``)."""


def first_folder_wins(folders: list[pd.DataFrame]) -> pd.DataFrame:
    """The curves of several run folders, read in the order given: a later folder's rows of an
    experiment (:data:`EXPERIMENT_KEY`) that an earlier folder holds are dropped, so a newer run
    of some environments, listed first, replaces an older run's curves of them (its other
    readings, older code) and the older run fills in the rest. One folder: unchanged."""
    kept: list[pd.DataFrame] = []
    seen: set[tuple] = set()
    for curves in folders:
        by = curves["trial_id"] if "trial_id" in curves.columns else pd.Series(0, index=curves.index)
        budget = curves["n_prefs"].groupby(by).transform("max")
        keys = [tuple(row) for row in curves.assign(budget=budget).reindex(columns=EXPERIMENT_KEY)
                .astype(object).where(lambda c: c.notna(), "?").astype(str).itertuples(index=False)]
        kept.append(curves[[key not in seen for key in keys]])
        seen.update(keys)
    return pd.concat(kept, ignore_index=True)


def with_settings(curves: pd.DataFrame) -> pd.DataFrame:
    """``curves`` with a ``setting`` column naming the settings that vary within its (env, dataset),
    e.g. ``"λ_T=1"`` (empty where none does: a board of one setting looks as before), and a
    ``ref_setting`` column, the same without the harness readings: what a reference row is paired
    on, as a reference depends on none of them (``pi-star-offline`` of a seed is the same under
    every oracle cut and selection, so an archive's strategies that ran under older harness
    readings still meet their references).

    Curves written before these columns existed count as one unknown setting.
    """
    if "setting" in curves.columns:
        return curves
    curves = curves.copy()
    for column in SETTING_COLUMNS:
        curves[column] = curves[column].astype(object).where(curves[column].notna(), "?") \
            if column in curves.columns else "?"
    curves["setting"] = _setting(curves)
    curves["ref_setting"] = _setting(curves.assign(readings=curves["readings"].map(_without_harness)))
    return curves


def _setting(curves: pd.DataFrame) -> pd.Series:
    """Per row: ``"name=value, ..."`` of the :data:`SETTING_COLUMNS` that vary within its (env, dataset)."""
    setting = pd.Series("", index=curves.index, dtype=object)
    for _, group in curves.groupby(["env", "dataset"], sort=False):
        varying = [c for c in SETTING_COLUMNS if group[c].nunique() > 1]
        if varying:
            setting.loc[group.index] = [
                ", ".join(f"{SETTING_COLUMNS[c]}={v:g}" if isinstance(v, float) else f"{SETTING_COLUMNS[c]}={v}"
                          for c, v in zip(varying, values))
                for values in group[varying].itertuples(index=False)]
    return setting


def _without_harness(described: object) -> object:
    """A ``readings`` cell without the harness readings (``oracle_cut``, ``selection``)."""
    if not isinstance(described, str) or described == "?":
        return described
    return describe({k: v for k, v in parse(described).items() if k not in HARNESS_READINGS})


def mean_ci(values: pd.Series) -> tuple[float, float]:
    """Mean and 95% normal half-width ``1.96·sd/√n`` (0 for a single value)."""
    values = values.dropna().astype(float)
    if values.empty:
        return float("nan"), float("nan")
    half = Z_95 * values.std(ddof=1) / np.sqrt(len(values)) if len(values) > 1 else 0.0
    return float(values.mean()), float(half)


def first_reaching(curve: pd.DataFrame, threshold: float) -> float:
    """Smallest checkpoint ``n_prefs`` whose score ≥ threshold, NaN when never reached."""
    hits = curve.loc[curve["score"] >= threshold, "n_prefs"]
    return float(hits.min()) if len(hits) else float("nan")


AT_COLUMNS = ("score", "transition_accuracy", "preference_accuracy")
"""Curve columns a measure ``COLUMN@N`` reads at ``N_p = N`` (:func:`value_at`)."""


def at_measure(measure: str) -> tuple[str, int] | None:
    """``(COLUMN, N)`` of a measure ``COLUMN@N`` with ``COLUMN`` in :data:`AT_COLUMNS`, else None."""
    column, _, n = measure.partition("@")
    return (column, int(n)) if column in AT_COLUMNS and n.isdigit() else None


def per_seed(curves: pd.DataFrame, epsilon: float, budgets: tuple[int, ...] = (),
             at: tuple[str, ...] = ()) -> pd.DataFrame:
    """One row per (strategy trial, seed): N_p to ``100 − ε``, N_p to within ε of
    ``pi-star-offline`` of the same (env, dataset, learner, ``ref_setting``, seed) (NaN also when there is no
    such reference: ``offline_score``, its score, is NaN then), the final score, ``auc``
    (:func:`score_auc`), ``score@N`` for each of ``budgets`` and each measure ``COLUMN@N`` of
    ``at`` (:func:`at_measure`)."""
    wanted = {**{f"score@{b}": ("score", b) for b in budgets}, **{m: at_measure(m) for m in at}}
    curves = with_settings(curves)
    refs = curves[curves["strategy"].isin(REFERENCE_ROWS)]
    # one value per (env, dataset, learner, setting, seed): runs under several labellers each carry the same
    # references; another learner's (an older run's, in a folder read beside) is another optimum
    offline = refs[refs["strategy"] == "pi-star-offline"].groupby(
        ["env", "dataset", "learner", "ref_setting", "seed"])["score"].mean()
    rows = []
    runs = curves[~curves["strategy"].isin(REFERENCE_ROWS)]
    for key, curve in runs.groupby([*GROUP, "seed"], sort=True):
        record = dict(zip([*GROUP, "seed"], key))
        curve = curve.sort_values("n_prefs")
        off = offline.get((record["env"], record["dataset"], record["learner"], curve["ref_setting"].iloc[0],
                           record["seed"]), np.nan)
        record.update(
            online=bool(curve["online"].iloc[0]),
            unsealed=_unsealed(curve),
            np_to_eps=first_reaching(curve, 100 - epsilon),
            np_to_stay=first_staying(curve, 100 - epsilon),
            np_to_offline=first_reaching(curve, off - epsilon) if np.isfinite(off) else np.nan,
            offline_score=off,
            final_score=float(curve["score"].iloc[-1]),
            auc=score_auc(curve),
            budget=int(curve["n_prefs"].max()),
            **{name: value_at(curve, *column_n) for name, column_n in wanted.items() if column_n},
        )
        rows.append(record)
    if not rows:  # no strategy trial (references alone): the columns, so that callers can group and select
        return pd.DataFrame(columns=[*GROUP, "seed", "online", "unsealed", "np_to_eps", "np_to_stay",
                                     "np_to_offline", "offline_score", "final_score", "auc", "budget",
                                     *(name for name, column_n in wanted.items() if column_n)])
    return pd.DataFrame(rows)


def _unsealed(curve: pd.DataFrame) -> bool:
    """Whether a trial ran unsealed (``--unsealed``); curves from before sealed mode carry no
    ``sealed`` column and are not marked."""
    return "sealed" in curve.columns and not curve["sealed"].fillna(True).astype(bool).all()


def first_staying(curve: pd.DataFrame, threshold: float) -> float:
    """Smallest checkpoint from which the score stays ≥ threshold to the end of the budget."""
    below = curve.loc[curve["score"] < threshold, "n_prefs"]
    after = curve.loc[curve["n_prefs"] > below.max(), "n_prefs"] if len(below) else curve["n_prefs"]
    return float(after.min()) if len(after) else float("nan")


def value_at(curve: pd.DataFrame, column: str, budget: int) -> float:
    """``column`` at the last checkpoint with ``n_prefs ≤ budget`` (NaN past the trial's budget,
    and where the curve does not record the column: older runs have no accuracies)."""
    if curve["n_prefs"].max() < budget or column not in curve.columns:
        return float("nan")
    return float(curve.loc[curve["n_prefs"] <= budget].sort_values("n_prefs")[column].iloc[-1])


def score_auc(curve: pd.DataFrame) -> float:
    """Mean score (0–100) over ``N_p`` from the first checkpoint to the last (the budget), each
    checkpoint's score held until the next one: the area under the step-wise curve divided by its
    width. A curve of one checkpoint gives that checkpoint's score."""
    curve = curve.sort_values("n_prefs")
    widths = np.diff(curve["n_prefs"].to_numpy(dtype=float))
    if widths.sum() <= 0:
        return float(curve["score"].iloc[-1])
    return float((curve["score"].to_numpy(dtype=float)[:-1] * widths).sum() / widths.sum())


def _np_cell(values: pd.Series) -> str:
    reached = values.notna().sum()
    if reached * 2 <= len(values):
        return f"✗ ({reached}/{len(values)})"
    mean, half = mean_ci(values)
    return f"{mean:.0f} ± {half:.0f} ({reached}/{len(values)})"


def _score_cell(values: pd.Series) -> str:
    if values.isna().all():
        return "–"
    mean, half = mean_ci(values)
    return f"{mean:.1f} ± {half:.1f}"


def summary(curves: pd.DataFrame, epsilon: float = 20.0, budgets: tuple[int, ...] = ()) -> pd.DataFrame:
    """The leaderboard as a frame: one row per (env, dataset, strategy, labeller, learner, setting)."""
    curves = with_settings(curves)
    seeds = per_seed(curves, epsilon, budgets)
    rows = []
    for key, group in seeds.groupby(GROUP, sort=True):
        record = dict(zip(GROUP, key))
        record.update(
            online=bool(group["online"].iloc[0]),
            unsealed=bool(group["unsealed"].any()),
            seeds=len(group),
            budget=int(group["budget"].max()),
            np_to_eps=_np_cell(group["np_to_eps"]),
            np_to_stay=_np_cell(group["np_to_stay"]),
            np_to_offline=_np_cell(group["np_to_offline"]) if group["offline_score"].notna().any() else "–",
            final_score=_score_cell(group["final_score"]),
            **{f"score@{b}": _score_cell(group[f"score@{b}"]) for b in budgets},
        )
        rows.append(record)
    refs = curves[curves["strategy"].isin(REFERENCE_ROWS)]
    for key, group in refs.groupby(GROUP, sort=True):
        record = dict(zip(GROUP, key))
        record.update(online=False, unsealed=False, seeds=group["seed"].nunique(), budget=0, np_to_eps="",
                      np_to_stay="", np_to_offline="", final_score=_score_cell(group["score"]),
                      **{f"score@{b}": "" for b in budgets})
        rows.append(record)
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    frame["_ref"] = frame["strategy"].isin(REFERENCE_ROWS)
    return frame.sort_values(["env", "dataset", "_ref", "online", "strategy", "setting"]).drop(columns="_ref")


PAIRED_BOOTSTRAP = 2000
"""Bootstrap resamples of the seeds for a paired difference's CI."""


MIN_SEEDS = 5
"""Fewest paired seeds a difference needs to count as significant: a bootstrap of two per-seed
differences excludes 0 whenever both have the same sign, which chance gives half the time (with 5
seeds, 1 time in 16)."""


def bootstrap_ci(differences: np.ndarray, rng: np.random.Generator) -> tuple[float, float, float]:
    """Mean of per-seed ``differences`` (n,) and its 95% percentile-bootstrap CI over seeds."""
    draws = rng.choice(differences, size=(PAIRED_BOOTSTRAP, len(differences)), replace=True).mean(axis=1)
    low, high = np.percentile(draws, [2.5, 97.5])
    return float(differences.mean()), float(low), float(high)


def paired(curves: pd.DataFrame, epsilon: float = 20.0, seed: int = 0) -> pd.DataFrame:
    """Per (env, dataset, labeller, learner) and pair of strategies (A, B): the per-seed differences
    A − B of ``N_p`` to ``100 − ε`` (a seed that never reached it counts as its budget, a lower
    bound) and of the final score, over the seeds both ran (they share datasets), with 95%
    bootstrap CIs. A difference whose CI excludes 0 over at least ``MIN_SEEDS`` seeds is ``significant``."""
    seeds = per_seed(curves, epsilon)
    rng = np.random.default_rng(seed)
    rows: list[dict[str, object]] = []
    if seeds.empty:
        return pd.DataFrame(rows)
    seeds = seeds.assign(np_censored=seeds["np_to_eps"].fillna(seeds["budget"].astype(float)))
    for key, group in seeds.groupby(["env", "dataset", "labeller", "learner", "setting"], sort=True):
        table = group.pivot_table(index="seed", columns="strategy", values=["np_censored", "final_score"])
        names = sorted(group["strategy"].unique())
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                both = table.xs(a, axis=1, level=1).add_suffix("_a").join(
                    table.xs(b, axis=1, level=1).add_suffix("_b")).dropna()
                if len(both) < 2:
                    continue
                record = dict(zip(["env", "dataset", "labeller", "learner", "setting"], key), a=a, b=b,
                              seeds=len(both))
                for measure in ("np_censored", "final_score"):
                    mean, low, high = bootstrap_ci((both[f"{measure}_a"] - both[f"{measure}_b"]).to_numpy(), rng)
                    record.update({f"{measure}_diff": mean, f"{measure}_low": low, f"{measure}_high": high,
                                   f"{measure}_significant": bool(low > 0 or high < 0) and len(both) >= MIN_SEEDS})
                rows.append(record)
    return pd.DataFrame(rows)


def paired_markdown(curves: pd.DataFrame, epsilon: float = 20.0) -> str:
    """The paired comparisons of :func:`paired` as markdown, one table per (env, dataset)."""
    table = paired(curves, epsilon)
    if table.empty:
        return ""
    lines = [
        "## Paired comparisons",
        "",
        f"Per seed A − B (the seeds share datasets), mean and 95% bootstrap CI over seeds; **bold** when "
        f"the CI excludes 0 over at least {MIN_SEEDS} seeds. `N_p` to {100 - epsilon:g} counts a seed "
        "that never reached it as its budget (a lower bound), so a negative Δ favours A.",
        "",
        "| env | dataset | labeller | " + ("setting | " if table["setting"].any() else "")
        + "A | B | seeds | Δ N_p to ε (A − B) | Δ final score (A − B) |",
        "|---|---|---|" + ("---|" if table["setting"].any() else "") + "---|---|---|---|---|",
    ]
    for _, row in table.iterrows():
        cells = []
        for measure, digits in (("np_censored", 0), ("final_score", 1)):
            cell = (f"{row[f'{measure}_diff']:.{digits}f} [{row[f'{measure}_low']:.{digits}f}, "
                    f"{row[f'{measure}_high']:.{digits}f}]")
            cells.append(f"**{cell}**" if row[f"{measure}_significant"] else cell)
        setting = f"{row.setting} | " if table["setting"].any() else ""
        lines.append(f"| {row.env} | {row.dataset} | {row.labeller} | {setting}{row.a} | {row.b} | {row.seeds} | "
                     f"{cells[0]} | {cells[1]} |")
    return "\n".join([*lines, ""])


def page(curves: pd.DataFrame, epsilon: float = 20.0, budgets: tuple[int, ...] = (),
         reference_labeller: str | None = None) -> str:
    """The leaderboard page of a run: :func:`to_markdown`, :func:`robustness_markdown` (when some
    environment ran under several labellers) and :func:`paired_markdown`."""
    return (to_markdown(curves, epsilon, budgets) + "\n" + robustness_markdown(curves, epsilon, reference_labeller)
            + paired_markdown(curves, epsilon))


def kendall_tau(first: list[str], second: list[str]) -> float:
    """Kendall's τ-a of two orders of the same names (1: same order, −1: reversed)."""
    pairs = [(a, b) for i, a in enumerate(first) for b in first[i + 1 :]]
    if not pairs:
        return float("nan")
    place = {name: i for i, name in enumerate(second)}
    return sum(1 if place[a] < place[b] else -1 for a, b in pairs) / len(pairs)


def robustness(curves: pd.DataFrame, epsilon: float = 20.0) -> pd.DataFrame:
    """Per (env, dataset, learner) run under two or more labellers: one row per (labeller,
    strategy) with ``np_to_eps`` and ``final_score`` cells (as :func:`summary`), the mean ``N_p``
    to ``100 − ε`` censored at the budget (a seed that never reached it counts as its budget),
    the mean final score (each with its 95% half-width ``np_half``, ``score_half``), and the
    strategy's ``rank`` under that labeller (1 = fewest preferences, ties by the higher final
    score)."""
    seeds = per_seed(curves, epsilon)
    if seeds.empty:
        return pd.DataFrame()
    seeds = seeds.assign(np_censored=seeds["np_to_eps"].fillna(seeds["budget"].astype(float)))
    rows = []
    for key, group in seeds.groupby(["env", "dataset", "learner"], sort=True):
        if group["labeller"].nunique() < 2:
            continue
        for labeller, runs in group.groupby("labeller", sort=True):
            stats = runs.groupby("strategy").agg(online=("online", "first"), seeds=("seed", "nunique"),
                                                 censored=("np_censored", "mean"),
                                                 score=("final_score", "mean"))
            order = stats.sort_values(["censored", "score"], ascending=[True, False]).index.tolist()
            for strategy, stat in stats.iterrows():
                one = runs[runs["strategy"] == strategy]
                rows.append(dict(zip(["env", "dataset", "learner"], key), labeller=labeller, strategy=strategy,
                                 online=bool(stat.online), seeds=int(stat.seeds),
                                 np_to_eps=_np_cell(one["np_to_eps"]), final_score=_score_cell(one["final_score"]),
                                 np_censored=float(stat.censored), np_half=mean_ci(one["np_censored"])[1],
                                 mean_score=float(stat.score), score_half=mean_ci(one["final_score"])[1],
                                 rank=order.index(strategy) + 1))
    return pd.DataFrame(rows)


def robustness_markdown(curves: pd.DataFrame, epsilon: float = 20.0, reference: str | None = None) -> str:
    """:func:`robustness` as markdown, per (env, dataset): ``N_p`` to ε and the final score of each
    strategy (rows) under each labeller (columns), then each labeller's order of the strategies
    and its Kendall τ to the ``reference`` labeller's order (default: the order by ``N_p``
    censored at the budget, averaged over all labellers)."""
    table = robustness(curves, epsilon)
    if table.empty:
        return ""
    lines = []
    for (env, dataset, learner), group in table.groupby(["env", "dataset", "learner"], sort=True):
        labellers = sorted(group["labeller"].unique())
        strategies = (group.groupby("strategy")[["np_censored", "mean_score"]].mean()
                      .sort_values(["np_censored", "mean_score"], ascending=[True, False]).index.tolist())
        online = group.groupby("strategy")["online"].first()
        cell = group.set_index(["strategy", "labeller"])
        pooled = "the order pooled over labellers"
        if reference is not None and reference in labellers:
            ref = group[group["labeller"] == reference].sort_values("rank")["strategy"].tolist()
            against = f"`{reference}`"
        else:
            ref, against = strategies, pooled
        head = "| strategy | " + " | ".join(labellers) + " |"
        rule = "|---|" + "---|" * len(labellers)
        lines += [f"## Robustness to the labeller: {env} — dataset `{dataset}`, learner `{learner}`", "",
                  f"`N_p` to reach {100 - epsilon:g} (reached/seeds; `✗` when at most half did), then the final "
                  "score, of each strategy under each labeller. Strategies are listed by `N_p` censored at the "
                  "budget, averaged over labellers.", ""]
        for measure in ("np_to_eps", "final_score"):
            lines += [f"**{'N_p to ε' if measure == 'np_to_eps' else 'final score'}**", "", head, rule]
            for strategy in strategies:
                name = f"{strategy} *(online)*" if online[strategy] else strategy
                values = [cell[measure].get((strategy, lab), "–") for lab in labellers]
                lines.append(f"| {name} | " + " | ".join(values) + " |")
            lines.append("")
        lines += [f"**Order of the strategies**, best first (fewest `N_p` to ε, censored at the budget; ties by "
                  f"the higher final score), and Kendall τ to {against}", "",
                  "| labeller | order | τ |", "|---|---|---|"]
        for labeller in labellers:
            order = group[group["labeller"] == labeller].sort_values("rank")["strategy"].tolist()
            common = [s for s in ref if s in order]
            tau = kendall_tau(common, [s for s in order if s in common])
            shown = "–" if np.isnan(tau) else f"{tau:+.2f}"  # fewer than two strategies in common
            lines.append(f"| {labeller} | {', '.join(order)} | {shown} |")
        lines.append("")
    return "\n".join([*lines, ""])


def to_markdown(curves: pd.DataFrame, epsilon: float = 20.0, budgets: tuple[int, ...] = ()) -> str:
    """Markdown leaderboard: per (env, dataset), strategies (offline, then online) and references.

    Online strategies are marked *(online)*, strategies any of whose trials ran ``--unsealed``
    *(unsealed)*; ``✗ (k/n)`` means at most half of
    the seeds reached the target within the budget. ``budgets`` adds the score
    at those fixed ``N_p`` (paper Table 4 form).
    """
    table = summary(curves, epsilon, budgets)
    if table.empty:
        return "No finished trials.\n"
    lines = []
    for (env, dataset), group in table.groupby(["env", "dataset"], sort=True):
        refs = group[group["strategy"].isin(REFERENCE_ROWS)]
        varied = bool(group["setting"].any())
        offline = curves[(curves["env"] == env) & (curves["dataset"] == dataset)
                         & (curves["strategy"] == "pi-star-offline")]["score"]
        gap = f"{100 - offline.mean():.1f}" if len(offline) else "n/a"
        lines += [
            f"## {env} — dataset `{dataset}`",
            "",
            f"`N_p` to reach a score of {100 - epsilon:g} (ε = {epsilon:g}): mean ± 95% CI over the "
            "seeds that reached it (reached/seeds); `✗` when at most half did. "
            "*Stays*: from that `N_p` on the score never falls below the target again. "
            f"`π*_offline` gap ε_T = {gap}; the next column is `N_p` to come within ε of "
            "`pi-star-offline`'s score of the same seed.",
            "",
            "| strategy | labeller | learner | " + ("setting | " if varied else "")
            + "N_p to ε | N_p to ε, stays | N_p to π*_offline − ε | "
            + "".join(f"score @ {b} | " for b in budgets) + "final score | budget |",
            "|---|---|---|---|---|---|" + "---|" * (len(budgets) + varied) + "---|---|",
        ]
        for _, row in pd.concat([group.drop(refs.index), refs]).iterrows():
            name = f"{row.strategy} *(online)*" if row.online else row.strategy
            name += " *(unsealed)*" if row.unsealed else ""
            if row.strategy in REFERENCE_ROWS:
                name = f"*{row.strategy}* (reference)"
            at = "".join(f"{row[f'score@{b}']} | " for b in budgets)
            setting = f"{row.setting} | " if varied else ""
            lines.append(
                f"| {name} | {row.labeller} | {row.learner} | {setting}{row.np_to_eps} | {row.np_to_stay} | "
                f"{row.np_to_offline} | {at}{row.final_score} | {row.budget or ''} |"
            )
        lines.append("")
    return "\n".join(lines)
