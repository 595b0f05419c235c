"""One strategy against baselines, paired by seed, with the scoreboard's verdict rules
(``run --baselines``).

Per (env, dataset, labeller), baseline B and measure, the per-seed difference MINE − B over the
seeds both ran, with its 95% bootstrap CI (``scoreboard``'s ``ahead`` comparisons, both ways):

- **ahead**: the CI lies on MINE's side of 0 (fewer preferences, or a higher score);
- **behind**: it lies on B's side;
- **inconclusive**: fewer than ``MIN_SEEDS`` (5) paired seeds, or ``np_to_eps`` on a dataset whose
  ``pi-star-offline`` does not reach ``100 − ε`` (the count measures the data, not the strategy);
- **no difference**: otherwise (the CI holds 0);
- **not run**: no curves of B, or of MINE, there.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from pbrl_bench.api.references import REFERENCE_ROWS
from pbrl_bench.report import scoreboard
from pbrl_bench.report.leaderboard import MIN_SEEDS

MEASURES = ("np_to_eps", "np_to_offline", "final_score", "auc")
"""What MINE is compared on (``scoreboard``'s measures)."""
VERDICTS = ("ahead", "behind", "no difference", "inconclusive", "not run")


def _claims(mine: str, baselines: list[str], places: list[tuple[str, str]]) -> dict[str, Any]:
    """A claims file (``scoreboard.load_claims`` form) of ``ahead`` claims MINE over each baseline,
    and each baseline over MINE, per (env, dataset) of ``places``."""
    claims = []
    for env, dataset in places:
        for base in baselines:
            for a, b in ((mine, base), (base, mine)):
                claims.append({"claim": f"{a} ahead of {b} on {env} {dataset}", "section": f"{env} `{dataset}`",
                               "kind": "ahead", "env": env, "dataset": dataset, "paper": "–", "page": "–",
                               "pairs": [[a, b]], "measure": list(MEASURES)})
    return {"claims": claims}


def _combined(forward: str, backward: str) -> str:
    if "not run" in (forward, backward):
        return "not run"
    if "inconclusive" in (forward, backward):
        return "inconclusive"
    return "ahead" if forward == "reproduced" else "behind" if backward == "reproduced" else "no difference"


def versus(curves: pd.DataFrame, mine: str, epsilon: float = 20.0) -> pd.DataFrame:
    """One row per (env, dataset, labeller, baseline, measure): MINE's and B's cells (mean ± 95%
    half-width), the paired difference with its CI (``detail``) and the ``verdict``."""
    runs = curves[~curves["strategy"].isin(REFERENCE_ROWS)]
    places = sorted(set(zip(runs["env"], runs["dataset"])))
    baselines = sorted(set(runs["strategy"]) - {mine})
    if not baselines:
        return pd.DataFrame(columns=["env", "dataset", "labeller", "baseline", "measure", "ours", "verdict",
                                     "detail"])
    board = scoreboard.scoreboard(curves, _claims(mine, baselines, places), epsilon)
    judged = board.set_index(["claim", "measure", "labeller"])
    forwards = {f"{mine} ahead of {b} on {env} {dataset}": (env, dataset, b) for env, dataset in places
                for b in baselines}
    rows = []
    for row in board[board["claim"].isin(list(forwards))].itertuples(index=False):
        env, dataset, base = forwards[row.claim]
        backward = judged.loc[(f"{base} ahead of {mine} on {env} {dataset}", row.measure, row.labeller)]
        rows.append({"env": env, "dataset": dataset, "labeller": row.labeller, "baseline": base,
                     "measure": row.measure, "ours": row.ours,
                     "verdict": _combined(row.verdict, backward["verdict"]),
                     "detail": row.reason.split(": ", 1)[-1]})
    return pd.DataFrame(rows)


def tally(table: pd.DataFrame) -> str:
    """The count of each verdict, e.g. ``"32 comparisons: 3 ahead, 29 inconclusive."``."""
    counts = table["verdict"].value_counts()
    return f"{len(table)} comparisons: " + ", ".join(f"{counts[v]} {v}" for v in VERDICTS if v in counts) + "."


def to_markdown(table: pd.DataFrame, mine: str, epsilon: float = 20.0) -> str:
    """The verdicts of :func:`versus` as a markdown section: the rules, one table, the tally."""
    if table.empty:
        return ""
    lines = [f"## {mine} against the baselines", "",
             f"Per seed {mine} − baseline over the seeds both ran (they share datasets), mean and 95% bootstrap "
             f"CI. **ahead** / **behind**: the CI excludes 0 on {mine}'s / the baseline's side (fewer "
             "preferences, a higher score); *no difference*: it holds 0; *inconclusive*: fewer than "
             f"{MIN_SEEDS} paired seeds, or `N_p` to {100 - epsilon:g} on a dataset whose `pi-star-offline` "
             f"scores below {100 - epsilon:g} on average. `N_p` counts a seed that never reached the target as "
             "its budget.", "",
             "| env | dataset | labeller | baseline | measure | ours (mean ± 95%) | Δ [95% CI] | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for row in table.itertuples(index=False):
        shown = f"**{row.verdict}**" if row.verdict in ("ahead", "behind") else row.verdict
        lines.append(f"| {row.env} | {row.dataset} | {row.labeller} | {row.baseline} | `{row.measure}` | "
                     f"{row.ours} | {row.detail} | {shown} |")
    return "\n".join([*lines, "", tally(table), ""])
