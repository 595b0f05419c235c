"""The paper's claims beside ours, each with a verdict (``pbrl-bench leaderboard --claims``).

A claims file (YAML; ``leaderboards/paper-claims.yaml``) lists the paper's numbers and the
direction of each claim; the verdicts come from the run folders' curves only:

- ``ahead`` claims (``measure``: ``np_to_eps``, ``np_to_offline``, ``final_score`` or
  ``score@N``) name pairs ``[A, B]``: A needs fewer preferences than B (``np_to_eps`` to come
  within ε of 100, ``np_to_offline`` within ε of the seed's ``pi-star-offline``; a seed that
  never reached the target counting as its budget) or scores higher. Per pair, the per-seed difference A − B
  (the seeds share datasets) and its 95% bootstrap CI.
- ``trend`` claims name an ordered list of ``datasets`` and ``falls``: the censored ``N_p``
  of the first dataset minus that of the last, per strategy, with its CI.
- ``interior`` claims name an ordered list of ``datasets``: the censored ``N_p`` is lowest
  at neither end; per strategy one comparison, which holds when the dataset of lowest mean is
  inside and both ends minus it have CIs above 0.

A comparison **holds** when its CI excludes 0 in the paper's direction and it pairs at least
``leaderboard.MIN_SEEDS`` (5) seeds. The verdict of a claim
(one per labeller present) is *reproduced* when all its comparisons hold, *partly* when some
do, *not* when none does, and *not run* when the curves lack a strategy or dataset it needs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.config import REFERENCE_ROWS
from pbrl_bench.report.leaderboard import MIN_SEEDS, bootstrap_ci, mean_ci, per_seed

KINDS = ("ahead", "trend", "interior")
MEASURES = ("np_to_eps", "np_to_offline", "final_score")
COUNTS = ("np_to_eps", "np_to_offline")
"""Measures that count preferences (lower is better, censored at the budget)."""


@dataclass(frozen=True)
class Comparison:
    """One per-seed difference: ``label`` (what minus what), its mean and CI, ``holds``."""

    label: str
    mean: float
    low: float
    high: float
    holds: bool

    def text(self, digits: int) -> str:
        return f"{self.label} {self.mean:+.{digits}f} [{self.low:+.{digits}f}, {self.high:+.{digits}f}]"


def load_claims(path: Path) -> dict[str, Any]:
    """The claims file, checked; one-line errors naming the file and the claim."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError, UnicodeDecodeError) as exc:
        raise PbrlBenchError(f"{path}: cannot read the claims ({' '.join(str(exc).split())[:200]})") from None
    if not isinstance(data, dict) or not isinstance(data.get("claims"), list) or not data["claims"]:
        raise PbrlBenchError(f"{path}: expected a mapping with a non-empty list 'claims'")
    for i, claim in enumerate(data["claims"]):
        where = f"{path}: claims[{i}]"
        if not isinstance(claim, dict) or claim.get("kind") not in KINDS:
            raise PbrlBenchError(f"{where}: kind must be one of {', '.join(KINDS)}")
        for key in ("claim", "env", "paper", "page"):
            if key not in claim:
                raise PbrlBenchError(f"{where}: missing {key!r}")
        if claim["kind"] == "ahead" and not (claim.get("pairs") and all(
                isinstance(p, list) and len(p) == 2 for p in claim["pairs"])):
            raise PbrlBenchError(f"{where}: 'pairs' must be a list of [A, B] strategy pairs")
        if claim["kind"] != "ahead" and not (isinstance(claim.get("datasets"), list)
                                             and len(claim["datasets"]) >= 2 and claim.get("strategies")):
            raise PbrlBenchError(f"{where}: 'datasets' (two or more, in order) and 'strategies' are required")
        measure = claim.get("measure", "np_to_eps")
        if measure not in MEASURES and not (measure.startswith("score@") and measure[6:].isdigit()):
            raise PbrlBenchError(f"{where}: measure must be one of {', '.join(MEASURES)} or score@N, "
                                 f"got {measure!r}")
    return data


def _seeds(curves: pd.DataFrame, epsilon: float, claims: list[dict[str, Any]]) -> pd.DataFrame:
    """Per-seed rows of ``curves`` (``np_to_eps`` and, where the seed has a ``pi-star-offline``,
    ``np_to_offline`` censored at the budget), with the claims' scores at budgets."""
    if curves.empty:
        return pd.DataFrame()
    budgets = sorted({int(c["measure"][6:]) for c in claims if str(c.get("measure", "")).startswith("score@")})
    seeds = per_seed(curves, epsilon, tuple(budgets))
    if seeds.empty:
        return seeds
    budget = seeds["budget"].astype(float)
    offline = seeds["np_to_offline"].where(seeds["offline_score"].isna(), seeds["np_to_offline"].fillna(budget))
    return seeds.assign(np_to_eps=seeds["np_to_eps"].fillna(budget), np_to_offline=offline)


def _difference(seeds: pd.DataFrame, measure: str, a: tuple[str, str], b: tuple[str, str],
                sign: int, label: str, rng: np.random.Generator) -> Comparison | None:
    """(strategy, dataset) ``a`` minus ``b`` per seed; holds when its CI has the sign ``sign``."""
    def values(key: tuple[str, str]) -> pd.Series:
        rows = seeds[(seeds["strategy"] == key[0]) & (seeds["dataset"] == key[1])]
        return rows.set_index("seed")[measure]

    both = pd.concat([values(a), values(b)], axis=1, keys=["a", "b"]).dropna()
    if len(both) < 2:
        return None
    mean, low, high = bootstrap_ci((both["a"] - both["b"]).to_numpy(), rng)
    if len(both) < MIN_SEEDS:
        return Comparison(f"{label} ({len(both)} seeds, fewer than {MIN_SEEDS})", mean, low, high, False)
    return Comparison(label, mean, low, high, bool(high < 0) if sign < 0 else bool(low > 0))


def _cell(seeds: pd.DataFrame, measure: str, strategy: str, dataset: str) -> str:
    values = seeds.loc[(seeds["strategy"] == strategy) & (seeds["dataset"] == dataset), measure]
    if values.empty:
        return f"{strategy}: –"
    mean, half = mean_ci(values)
    if measure in COUNTS:
        values = values.dropna()
        if values.empty:
            return f"{strategy}: – (no pi-star-offline)"
        reached = int((values < seeds.loc[values.index, "budget"]).sum())
        return f"{strategy}: {mean:.0f} ± {half:.0f} ({reached}/{len(values)} reached)"
    return f"{strategy}: {mean:.1f} ± {half:.1f}"


def _interior(seeds: pd.DataFrame, measure: str, strategy: str, datasets: list[str], means: list[float],
              digits: int, rng: np.random.Generator) -> Comparison | None:
    """One comparison for an ``interior`` claim on one strategy: it holds when the dataset of lowest
    mean is at neither end and both ends are higher, each with a CI above 0."""
    best = datasets[int(np.nanargmin(means))]
    if best in (datasets[0], datasets[-1]):
        return Comparison(f"{strategy} lowest at the end {best}", np.nan, np.nan, np.nan, False)
    ends = [_difference(seeds, measure, (strategy, end), (strategy, best), 1, f"{end} − {best}", rng)
            for end in (datasets[0], datasets[-1])]
    if any(end is None for end in ends):
        return None
    both = [end for end in ends if end is not None]
    return Comparison(f"{strategy} " + " and ".join(end.text(digits) for end in both), np.nan, np.nan, np.nan,
                      all(end.holds for end in both))


def _judge(claim: dict[str, Any], seeds: pd.DataFrame, rng: np.random.Generator) -> tuple[str, str, str]:
    """(ours, verdict, reason) of one claim on one labeller's per-seed rows."""
    measure = claim.get("measure", "np_to_eps")
    lower = measure in COUNTS
    digits = 0 if lower else 1
    comparisons: list[Comparison | None] = []
    if claim["kind"] == "ahead":
        dataset = claim.get("dataset", "paper")
        names = list(dict.fromkeys(s for pair in claim["pairs"] for s in pair))
        ours = "; ".join(_cell(seeds, measure, s, dataset) for s in names)
        for a, b in claim["pairs"]:
            comparisons.append(_difference(seeds, measure, (a, dataset), (b, dataset), -1 if lower else 1,
                                           f"{a} − {b}", rng))
    else:
        first, last = claim["datasets"][0], claim["datasets"][-1]
        cells = []
        for strategy in claim["strategies"]:
            means = [seeds.loc[(seeds["strategy"] == strategy) & (seeds["dataset"] == d), measure].mean()
                     for d in claim["datasets"]]
            cells.append(f"{strategy}: " + " → ".join("–" if np.isnan(m) else f"{m:.0f}" for m in means))
            if claim["kind"] == "trend":
                sign = 1 if claim.get("falls", True) else -1
                comparisons.append(_difference(seeds, measure, (strategy, first), (strategy, last), sign,
                                               f"{strategy} {first} − {last}", rng))
            elif np.isnan(means).all():
                comparisons.append(None)
            else:
                comparisons.append(_interior(seeds, measure, strategy, claim["datasets"], means, digits, rng))
        ours = "; ".join(cells)
    if any(c is None for c in comparisons):
        return ours, "not run", "no curves for every strategy and dataset the claim needs"
    done = [c for c in comparisons if c is not None]
    held = sum(c.holds for c in done)
    verdict = "reproduced" if held == len(done) else "partly" if held else "not"
    reason = "; ".join(c.label if np.isnan(c.mean) else c.text(digits) for c in done)
    return ours, verdict, f"{held}/{len(done)} hold: {reason}"


def of_trials(curves: pd.DataFrame, trial_ids: set[str]) -> pd.DataFrame:
    """The curves of the strategy trials ``trial_ids`` and the references of their (env, dataset,
    seed), whatever their references' ids (older runs wrote them with the budget)."""
    runs = curves[curves["trial_id"].isin(trial_ids)]
    keys = set(zip(runs["env"], runs["dataset"], runs["seed"]))
    refs = curves[curves["strategy"].isin(REFERENCE_ROWS)]
    mine = [key in keys for key in zip(refs["env"], refs["dataset"], refs["seed"])]
    return pd.concat([refs[mine], runs.loc[~runs["strategy"].isin(REFERENCE_ROWS)]], ignore_index=True)


def _trials_or_none(suite_trials: Callable[[str], set[str]], name: str) -> set[str]:
    """The suite's trial ids; none when no such suite is installed (its claims are not run)."""
    try:
        return suite_trials(name)
    except PbrlBenchError:
        return set()


def scoreboard(curves: pd.DataFrame, claims: dict[str, Any], epsilon: float = 20.0,
               suite_trials: Callable[[str], set[str]] | None = None) -> pd.DataFrame:
    """One row per (claim, labeller present for its environment): claim, section, labeller,
    paper, ours, verdict, reason, page. ``suite_trials(name)``: the trial ids of the suite a
    claim names (``suite``), whose curves alone it is judged on (a run folder of ``paper``
    holds several suites' trials of one environment)."""
    rows = []
    for claim in claims["claims"]:
        chosen = curves if suite_trials is None or "suite" not in claim else of_trials(
            curves, _trials_or_none(suite_trials, claim["suite"]))
        seeds = _seeds(chosen[chosen["env"] == claim["env"]], epsilon, [claim])
        labellers = sorted(seeds["labeller"].unique()) if not seeds.empty else ["–"]
        for labeller in labellers:
            rng = np.random.default_rng(0)
            rows_of = seeds[seeds["labeller"] == labeller] if not seeds.empty else seeds
            if rows_of.empty:
                ours, verdict, reason = "–", "not run", "no curves of this environment"
            else:
                ours, verdict, reason = _judge(claim, rows_of, rng)
            rows.append({"section": claim.get("section", ""), "claim": claim["claim"], "labeller": labeller,
                         "paper": claim["paper"], "ours": ours, "verdict": verdict, "reason": reason,
                         "page": claim["page"]})
    return pd.DataFrame(rows)


def to_markdown(board: pd.DataFrame) -> str:
    """The scoreboard as one markdown table."""
    lines = ["| section | claim | labeller | paper | ours | verdict | measured reason | detail |",
             "|---|---|---|---|---|---|---|---|"]
    for row in board.itertuples(index=False):
        verdict = f"**{row.verdict}**" if row.verdict == "reproduced" else row.verdict
        lines.append(f"| {row.section} | {row.claim} | {row.labeller} | {row.paper} | {row.ours} | {verdict} | "
                     f"{row.reason} | [{row.page}]({row.page}) |")
    counts = board["verdict"].value_counts()
    tally = ", ".join(f"{counts[v]} {v}" for v in ("reproduced", "partly", "not", "not run") if v in counts)
    return "\n".join([*lines, "", f"{len(board)} verdicts: {tally}.", ""])
