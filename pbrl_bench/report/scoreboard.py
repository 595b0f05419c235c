"""The paper's claims beside ours, each with a verdict (``pbrl-bench leaderboard --claims``).

A claims file (YAML; ``leaderboards/paper-claims.yaml``) lists the paper's numbers, where the
paper makes each claim (``section``: a table, figure or section) and its direction; the verdicts
come from the run folders' curves only. A claim is judged on every measure it lists
(``measure``: one name or a list; one row each), per labeller:

- measures: ``np_to_eps`` (preferences to come within ε of 100), ``np_to_offline`` (within ε of
  the seed's ``pi-star-offline``), both counting a seed that never reached the target as its
  budget; ``final_score``; ``auc`` (the mean score over ``N_p`` from 0 to the budget, step-wise
  between checkpoints); ``COLUMN@N``, a curve column at ``N_p = N``: ``score@N``, and (paper
  Fig. 6) ``transition_accuracy@N`` and ``preference_accuracy@N``, the models' accuracies in
  percent (``experiment/accuracy.py``; curves from before they were recorded leave such a claim
  *not run*).
- ``ahead`` claims name pairs ``[A, B]``: A needs fewer preferences than B or scores higher. Per
  pair, the per-seed difference A − B (the seeds share datasets) and its 95% bootstrap CI.
- ``no_worse`` claims name pairs and a ``tolerance`` in the measure's unit: A is at most that much
  worse than B (the CI of A − B lies below ``+tolerance`` for a count, above ``−tolerance`` for
  a score). For the paper's ties, e.g. "4 ± 2" for both.
- ``trend`` claims name an ordered list of ``datasets`` and ``falls`` (default true): the
  measure on the first dataset minus that on the last, per strategy, with its CI.
- ``interior`` claims name an ordered list of ``datasets``: the measure is best (the lowest
  censored ``N_p``, the highest score or accuracy) at neither end; per strategy one comparison,
  which holds when the dataset of best mean is inside and it beats both ends, each difference
  with a CI on its side of 0.

A comparison **holds** when its CI lies on the paper's side of the bound (0, or the tolerance).
It is **inconclusive**, whatever its CI, when it pairs fewer than ``leaderboard.MIN_SEEDS`` (5)
seeds, or when it is measured by ``np_to_eps`` on a dataset whose ``pi-star-offline`` (the
optimum of the learned model under the true reward) does not reach the target: its mean score
over the seeds is below 100 − ε, so an offline strategy's ``N_p`` measures the data, not the
strategy. Otherwise it **fails**. The verdict of a claim, on one measure and labeller:

- *not run* when the curves lack a strategy, dataset or measure it needs;
- else, when a comparison fails: *partly* when another holds, *not* when none does
  (inconclusive ones do not rescue it);
- else *inconclusive* when any comparison is;
- else *reproduced*: every comparison holds.

``verdict_table`` renders the verdicts alone; the CLI writes it between the markers of
``markers(NAME)`` in the README beside the board, so that README and board cannot disagree.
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
from pbrl_bench.api.references import REFERENCE_ROWS
from pbrl_bench.report.leaderboard import AT_COLUMNS, MIN_SEEDS, at_measure, bootstrap_ci, mean_ci, per_seed

KINDS = ("ahead", "no_worse", "trend", "interior")
COUNTS = ("np_to_eps", "np_to_offline")
"""Measures that count preferences (lower is better, censored at the budget)."""
MEASURES = (*COUNTS, "final_score", "auc")
VERDICTS = ("reproduced", "partly", "not", "inconclusive", "not run")
FIELDS = ("claim", "section", "kind", "env", "paper", "page", "suite", "dataset", "measure", "pairs",
          "datasets", "strategies", "falls", "tolerance")
REQUIRED = ("section", "env", "paper", "page")
"""Fields every claim needs besides ``claim`` and ``kind`` (non-empty text)."""


@dataclass(frozen=True)
class Comparison:
    """One per-seed difference: ``label`` (what minus what), its mean and CI, whether its CI
    ``holds`` the paper's side, and ``doubt``: why it is inconclusive (empty when it is not)."""

    label: str
    mean: float
    low: float
    high: float
    holds: bool
    doubt: tuple[str, ...] = ()

    def core(self, digits: int) -> str:
        """The label, with the mean and CI where there is one."""
        if np.isnan(self.mean):
            return self.label
        return f"{self.label} {self.mean:+.{digits}f} [{self.low:+.{digits}f}, {self.high:+.{digits}f}]"

    def text(self, digits: int) -> str:
        return self.core(digits) + (f" (inconclusive: {'; '.join(self.doubt)})" if self.doubt else "")


def measures(claim: dict[str, Any]) -> list[str]:
    """The measures a claim is judged on, in its order (``np_to_eps`` when it names none)."""
    measure = claim.get("measure", "np_to_eps")
    return [measure] if isinstance(measure, str) else list(measure)


def load_claims(path: Path) -> dict[str, Any]:
    """The claims file, checked: a bad one raises a one-line error naming the file, the claim
    (its index and text) and the field."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError, UnicodeDecodeError) as exc:
        raise PbrlBenchError(f"{path}: cannot read the claims ({' '.join(str(exc).split())[:200]})") from None
    if not isinstance(data, dict) or not isinstance(data.get("claims"), list) or not data["claims"]:
        raise PbrlBenchError(f"{path}: expected a mapping with a non-empty list 'claims'")
    seen: dict[str, int] = {}
    for i, claim in enumerate(data["claims"]):
        _check(claim, f"{path}: claims[{i}]")
        if claim["claim"] in seen:
            raise PbrlBenchError(f"{path}: claims[{i}] ({claim['claim'][:80]!r}): field 'claim' repeats "
                                 f"claims[{seen[claim['claim']]}]")
        seen[claim["claim"]] = i
    return data


def _text(value: Any) -> bool:
    return isinstance(value, str) and bool(value.strip())


def _names(value: Any, least: int) -> bool:
    """Whether ``value`` is a list of at least ``least`` non-empty strings."""
    return isinstance(value, list) and len(value) >= least and all(_text(v) for v in value)


def _measure_ok(measure: Any) -> bool:
    return isinstance(measure, str) and (measure in MEASURES or at_measure(measure) is not None)


def _check(claim: Any, where: str) -> None:
    """Raise a one-line error at the first bad field of one claim (``where``: file and index)."""
    if not isinstance(claim, dict):
        raise PbrlBenchError(f"{where}: expected a mapping of fields, got {type(claim).__name__}")
    if not _text(claim.get("claim")):
        raise PbrlBenchError(f"{where}: field 'claim' (the claim's text) is missing or empty")
    name = f"{where} ({claim['claim'][:80]!r})"

    def bad(field: str, why: str) -> PbrlBenchError:
        return PbrlBenchError(f"{name}: field {field!r} {why}")

    unknown = [key for key in claim if key not in FIELDS]
    if unknown:
        raise bad(str(unknown[0]), f"is not a claim field ({', '.join(FIELDS)})")
    if claim.get("kind") not in KINDS:
        raise bad("kind", f"must be one of {', '.join(KINDS)}, got {claim.get('kind')!r}")
    for key in (*REQUIRED, *(k for k in ("suite", "dataset") if k in claim)):
        if not _text(claim.get(key)):
            raise bad(key, "must be non-empty text" if key in claim else "is missing")
    if claim["kind"] in ("ahead", "no_worse"):
        if not (isinstance(claim.get("pairs"), list) and claim["pairs"]
                and all(_names(p, 2) and len(p) == 2 for p in claim["pairs"])):
            raise bad("pairs", "must be a list of [A, B] strategy pairs")
    elif not _names(claim.get("datasets"), 2):
        raise bad("datasets", "must list two or more datasets, in order")
    elif not _names(claim.get("strategies"), 1):
        raise bad("strategies", "must list one or more strategies")
    tolerance = claim.get("tolerance")
    if claim["kind"] == "no_worse" and (isinstance(tolerance, bool) or not isinstance(tolerance, (int, float))
                                        or not tolerance >= 0):
        raise bad("tolerance", f"must be a number ≥ 0 for a no_worse claim, got {tolerance!r}")
    if claim["kind"] != "no_worse" and "tolerance" in claim:
        raise bad("tolerance", "is for no_worse claims only")
    if "falls" in claim and (claim["kind"] != "trend" or not isinstance(claim["falls"], bool)):
        raise bad("falls", "must be true or false, on a trend claim only")
    listed = claim.get("measure", "np_to_eps")
    if not (_measure_ok(listed) or (isinstance(listed, list) and listed and all(map(_measure_ok, listed)))):
        raise bad("measure", f"must be one of {', '.join(MEASURES)} or COLUMN@N (COLUMN one of "
                             f"{', '.join(AT_COLUMNS)}), or a list of them, got {listed!r}")


def _seeds(curves: pd.DataFrame, epsilon: float, at: tuple[str, ...]) -> pd.DataFrame:
    """Per-seed rows of ``curves`` (``np_to_eps`` and, where the seed has a ``pi-star-offline``,
    ``np_to_offline`` censored at the budget), with the measures ``at`` (``COLUMN@N``)."""
    if curves.empty:
        return pd.DataFrame()
    seeds = per_seed(curves, epsilon, at=at)
    if seeds.empty:
        return seeds
    budget = seeds["budget"].astype(float)
    offline = seeds["np_to_offline"].where(seeds["offline_score"].isna(), seeds["np_to_offline"].fillna(budget))
    return seeds.assign(np_to_eps=seeds["np_to_eps"].fillna(budget), np_to_offline=offline)


def _unreachable(seeds: pd.DataFrame, dataset: str, seed_ids: pd.Index, epsilon: float) -> str:
    """Why ``N_p`` to 100 − ε cannot be judged on ``dataset``: the mean ``pi-star-offline``
    score (0–100) over ``seed_ids`` is below 100 − ε ("" when it is not, or there is none)."""
    rows = seeds[(seeds["dataset"] == dataset) & seeds["seed"].isin(seed_ids)].drop_duplicates("seed")
    offline = rows["offline_score"].mean()
    if np.isnan(offline) or offline >= 100 - epsilon:
        return ""
    return f"pi-star-offline of {dataset} reaches {offline:.1f} < 100 − ε = {100 - epsilon:g}"


def _doubt(seeds: pd.DataFrame, measure: str, datasets: list[str], seed_ids: pd.Index,
           epsilon: float) -> tuple[str, ...]:
    """Why a comparison over ``seed_ids`` on ``datasets`` is inconclusive, empty when it is not:
    fewer than ``MIN_SEEDS`` seeds, or (``np_to_eps``) a dataset whose target is out of reach."""
    doubts = [f"{len(seed_ids)} seeds, fewer than {MIN_SEEDS}"] if len(seed_ids) < MIN_SEEDS else []
    if measure == "np_to_eps":
        doubts += [_unreachable(seeds, d, seed_ids, epsilon) for d in dict.fromkeys(datasets)]
    return tuple(d for d in doubts if d)


def _difference(seeds: pd.DataFrame, measure: str, a: tuple[str, str], b: tuple[str, str], bound: float,
                below: bool, label: str, rng: np.random.Generator, epsilon: float) -> Comparison | None:
    """(strategy, dataset) ``a`` minus ``b`` per seed; it holds when its CI lies below ``bound``
    (``below``) or above it. None when no seed has both."""
    def values(key: tuple[str, str]) -> pd.Series:
        rows = seeds[(seeds["strategy"] == key[0]) & (seeds["dataset"] == key[1])]
        return rows.set_index("seed")[measure]

    both = pd.concat([values(a), values(b)], axis=1, keys=["a", "b"]).dropna()
    if both.empty:
        return None
    mean, low, high = bootstrap_ci((both["a"] - both["b"]).to_numpy(), rng)
    return Comparison(label, mean, low, high, bool(high < bound) if below else bool(low > bound),
                      _doubt(seeds, measure, [a[1], b[1]], both.index, epsilon))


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


def _pairs(claim: dict[str, Any], measure: str, seeds: pd.DataFrame, epsilon: float,
           rng: np.random.Generator) -> tuple[str, list[Comparison | None]]:
    """(ours, comparisons) of an ``ahead`` or ``no_worse`` claim: one comparison per pair."""
    dataset = claim.get("dataset", "paper")
    lower = measure in COUNTS
    tolerance = float(claim.get("tolerance", 0))
    bound = tolerance if lower else -tolerance
    suffix = f" (tolerance {tolerance:g})" if claim["kind"] == "no_worse" else ""
    names = list(dict.fromkeys(s for pair in claim["pairs"] for s in pair))
    ours = "; ".join(_cell(seeds, measure, s, dataset) for s in names)
    return ours, [_difference(seeds, measure, (a, dataset), (b, dataset), bound, lower, f"{a} − {b}{suffix}", rng,
                              epsilon) for a, b in claim["pairs"]]


def _interior(seeds: pd.DataFrame, measure: str, strategy: str, datasets: list[str], means: list[float],
              digits: int, rng: np.random.Generator, epsilon: float) -> Comparison | None:
    """One comparison for an ``interior`` claim on one strategy: it holds when the dataset of best
    mean (lowest for a count, highest otherwise) is at neither end and beats both ends, each
    difference with a CI on its side of 0."""
    lower = measure in COUNTS
    best = datasets[int(np.nanargmin(means) if lower else np.nanargmax(means))]
    if best in (datasets[0], datasets[-1]):
        seed_ids = pd.Index(seeds.loc[(seeds["strategy"] == strategy) & (seeds["dataset"] == best), "seed"])
        return Comparison(f"{strategy} {'lowest' if lower else 'highest'} at the end {best}", np.nan, np.nan,
                          np.nan, False, _doubt(seeds, measure, datasets, seed_ids, epsilon))
    ends = [_difference(seeds, measure, (strategy, end), (strategy, best), 0, False, f"{end} − {best}", rng,
                        epsilon) if lower else
            _difference(seeds, measure, (strategy, best), (strategy, end), 0, False, f"{best} − {end}", rng,
                        epsilon) for end in (datasets[0], datasets[-1])]
    both = [end for end in ends if end is not None]
    if len(both) < len(ends):
        return None
    return Comparison(f"{strategy} " + " and ".join(end.core(digits) for end in both), np.nan, np.nan, np.nan,
                      all(end.holds for end in both), tuple(dict.fromkeys(d for end in both for d in end.doubt)))


def _sweep(claim: dict[str, Any], measure: str, seeds: pd.DataFrame, digits: int, epsilon: float,
           rng: np.random.Generator) -> tuple[str, list[Comparison | None]]:
    """(ours, comparisons) of a ``trend`` or ``interior`` claim: one comparison per strategy."""
    datasets = claim["datasets"]
    cells: list[str] = []
    comparisons: list[Comparison | None] = []
    for strategy in claim["strategies"]:
        means = [seeds.loc[(seeds["strategy"] == strategy) & (seeds["dataset"] == d), measure].mean()
                 for d in datasets]
        cells.append(f"{strategy}: " + " → ".join("–" if np.isnan(m) else f"{m:.{digits}f}" for m in means))
        if claim["kind"] == "trend":
            comparisons.append(_difference(seeds, measure, (strategy, datasets[0]), (strategy, datasets[-1]), 0,
                                           not claim.get("falls", True),
                                           f"{strategy} {datasets[0]} − {datasets[-1]}", rng, epsilon))
        elif np.isnan(means).all():
            comparisons.append(None)
        else:
            comparisons.append(_interior(seeds, measure, strategy, datasets, means, digits, rng, epsilon))
    return "; ".join(cells), comparisons


def _verdict(comparisons: list[Comparison | None], digits: int) -> tuple[str, str]:
    """(verdict, reason) from a claim's comparisons, by the precedence of the module docstring."""
    if any(c is None for c in comparisons):
        return "not run", "no curves for every strategy and dataset the claim needs"
    done = [c for c in comparisons if c is not None]
    held = sum(c.holds and not c.doubt for c in done)
    doubtful = sum(bool(c.doubt) for c in done)
    failed = len(done) - held - doubtful
    verdict = ("partly" if held else "not") if failed else "inconclusive" if doubtful else "reproduced"
    head = f"{held}/{len(done)} hold" + (f", {doubtful} inconclusive" if doubtful else "")
    return verdict, f"{head}: " + "; ".join(c.text(digits) for c in done)


def _judge(claim: dict[str, Any], measure: str, seeds: pd.DataFrame, epsilon: float,
           rng: np.random.Generator) -> tuple[str, str, str]:
    """(ours, verdict, reason) of one claim on one measure and one labeller's per-seed rows."""
    digits = 0 if measure in COUNTS else 1
    if claim["kind"] in ("ahead", "no_worse"):
        ours, comparisons = _pairs(claim, measure, seeds, epsilon, rng)
    else:
        ours, comparisons = _sweep(claim, measure, seeds, digits, epsilon, rng)
    return (ours, *_verdict(comparisons, digits))


def of_trials(curves: pd.DataFrame, trial_ids: set[str]) -> pd.DataFrame:
    """The curves of the strategy trials ``trial_ids`` and the references of their (env, dataset,
    learner, seed), whatever their references' ids (older runs wrote them with the budget); another
    learner's references of the same seed (an older run's) are not theirs."""
    runs = curves[curves["trial_id"].isin(trial_ids)]
    keys = set(zip(runs["env"], runs["dataset"], runs["learner"], runs["seed"]))
    refs = curves[curves["strategy"].isin(REFERENCE_ROWS)]
    mine = [key in keys for key in zip(refs["env"], refs["dataset"], refs["learner"], refs["seed"])]
    return pd.concat([refs[mine], runs.loc[~runs["strategy"].isin(REFERENCE_ROWS)]], ignore_index=True)


def _trials_or_none(suite_trials: Callable[[str], set[str]], name: str) -> set[str]:
    """The suite's trial ids; none when no such suite is installed (its claims are not run)."""
    try:
        return suite_trials(name)
    except PbrlBenchError:
        return set()


def at_measures(claims: list[dict[str, Any]]) -> tuple[str, ...]:
    """Every ``COLUMN@N`` the claims measure, sorted."""
    return tuple(sorted({m for c in claims for m in measures(c) if at_measure(m) is not None}))


def claim_seeds(curves: pd.DataFrame, claim: dict[str, Any], epsilon: float, at: tuple[str, ...],
                suite_trials: Callable[[str], set[str]] | None = None) -> pd.DataFrame:
    """The per-seed rows a claim is judged on: its environment's, of its ``suite``'s trials when
    ``suite_trials`` is given (:func:`scoreboard`), counts censored at the budget."""
    suite = claim.get("suite")
    chosen = curves if suite is None or suite_trials is None else of_trials(
        curves, _trials_or_none(suite_trials, suite))
    return _seeds(chosen[chosen["env"] == claim["env"]], epsilon, at)


def scoreboard(curves: pd.DataFrame, claims: dict[str, Any], epsilon: float = 20.0,
               suite_trials: Callable[[str], set[str]] | None = None) -> pd.DataFrame:
    """One row per (claim, measure, labeller present for its environment): section, claim,
    measure, labeller, paper, ours, verdict, reason, page. ``suite_trials(name)``: the trial ids
    of the suite a claim names (``suite``), whose curves alone it is judged on (a run folder of
    ``paper`` holds several suites' trials of one environment)."""
    at = at_measures(claims["claims"])
    per_key: dict[tuple[str, str | None], pd.DataFrame] = {}
    rows = []
    for claim in claims["claims"]:
        suite = claim.get("suite") if suite_trials is not None else None
        if (claim["env"], suite) not in per_key:
            per_key[claim["env"], suite] = claim_seeds(curves, claim, epsilon, at, suite_trials)
        seeds = per_key[claim["env"], suite]
        labellers = sorted(seeds["labeller"].unique()) if not seeds.empty else ["–"]
        for measure in measures(claim):
            for labeller in labellers:
                rows_of = seeds[seeds["labeller"] == labeller] if not seeds.empty else seeds
                if rows_of.empty:
                    ours, verdict, reason = "–", "not run", "no curves of this environment"
                else:
                    ours, verdict, reason = _judge(claim, measure, rows_of, epsilon, np.random.default_rng(0))
                rows.append({"section": claim["section"], "claim": claim["claim"], "measure": measure,
                             "labeller": labeller, "paper": claim["paper"], "ours": ours, "verdict": verdict,
                             "reason": reason, "page": claim["page"]})
    return pd.DataFrame(rows)


def tally(board: pd.DataFrame) -> str:
    """The count of each verdict, e.g. ``"38 verdicts: 7 reproduced, 1 partly, 30 not."``."""
    counts = board["verdict"].value_counts()
    return f"{len(board)} verdicts: " + ", ".join(f"{counts[v]} {v}" for v in VERDICTS if v in counts) + "."


def _shown(verdict: str) -> str:
    return f"**{verdict}**" if verdict == "reproduced" else verdict


def to_markdown(board: pd.DataFrame) -> str:
    """The scoreboard as one markdown table, then its tally."""
    readings = "readings" in board.columns  # the board of readings' column (report.readings_board)
    lines = ["| section | claim | measure | labeller | paper | ours | verdict | measured reason | detail |"
             + (" under other readings |" if readings else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|" if readings else "")]
    for row in board.itertuples(index=False):
        lines.append(f"| {row.section} | {row.claim} | `{row.measure}` | {row.labeller} | {row.paper} | "
                     f"{row.ours} | {_shown(row.verdict)} | {row.reason} | [{row.page}]({row.page}) |"
                     + (f" {row.readings} |" if readings else ""))
    return "\n".join([*lines, "", tally(board), ""])


def verdict_table(board: pd.DataFrame) -> str:
    """The verdicts alone: one row per (claim, measure), a column per labeller, then the tally;
    the block the CLI writes into the README beside the board (``board``: the board or its csv)."""
    labellers = sorted(set(board["labeller"]) - {"–"}) or ["–"]
    lines = ["| section | claim | measure | " + " | ".join(labellers) + " |",
             "|---|---|---|" + "---|" * len(labellers)]
    for (section, claim, measure), group in board.groupby(["section", "claim", "measure"], sort=False):
        verdicts: dict[str, str] = dict(zip(group["labeller"], group["verdict"]))
        cells = [_shown(verdicts.get(lab) or verdicts.get("–") or "–") for lab in labellers]
        lines.append(f"| {section} | {claim} | `{measure}` | " + " | ".join(cells) + " |")
    return "\n".join([*lines, "", tally(board)])


def markers(name: str) -> tuple[str, str]:
    """The lines that open and close the verdicts of board ``name`` in a README."""
    return (f"<!-- {name}.md verdicts: written by `pbrl-bench leaderboard --claims`, do not edit -->",
            f"<!-- end of {name}.md verdicts -->")


def with_block(text: str, name: str, block: str) -> str:
    """``text`` (a README) with what lies between the markers of board ``name`` replaced by
    ``block``; ``text`` itself when it has no such markers."""
    begin, end = markers(name)
    if begin not in text:
        return text
    head, rest = text.split(begin, 1)
    if end not in rest:
        raise PbrlBenchError(f"the README opens the {name}.md verdicts ({begin}) but never closes them ({end})")
    return f"{head}{begin}\n{block}\n{end}{rest.split(end, 1)[1]}"
