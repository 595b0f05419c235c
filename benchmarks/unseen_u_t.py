"""``u_T`` on (s, a) the data never took: the members' disagreement, or the largest ``u_T``.

Usage: ``python benchmarks/unseen_u_t.py ENV SEEDS [BUDGET]`` (e.g. ``gridworld 20 160``).

Runs, on the same seeds and in one invocation, the references and the three offline-
comparable strategies under the reading ``u_T_unseen=disagreement`` (the members'
disagreement everywhere) and ``u_T_unseen=max`` (``2·r_max`` where the data has no visit).
Prints per mode and strategy the final score (mean ± 1.96·sd/√n), how many seeds end at
80 or more, and the ``N_p`` from which the score stays at 80.
"""

from __future__ import annotations

import sys

import pandas as pd

import pbrl_bench
from pbrl_bench.report.leaderboard import mean_ci, per_seed

STRATEGIES = ("references", "sim-oprl", "oprl-uncertainty", "oprl-uniform")


def run(env: str, seeds: int, budget: int) -> pd.DataFrame:
    curves = []
    for mode in ("disagreement", "max"):
        for strategy in STRATEGIES:
            for seed in range(seeds):
                config = {"env": env, "strategy": strategy, "budget": budget, "seed": seed,
                          "kind": "references" if strategy == "references" else "elicitation",
                          "readings": {"u_T_unseen": mode}}
                curve = pbrl_bench.run_trial(config)
                curves.append(curve.assign(mode=mode))
    return pd.concat(curves, ignore_index=True)


def report(curves: pd.DataFrame) -> str:
    lines = ["| mode | strategy | seeds | final score | ends ≥ 80 | N_p to 80, stays |",
             "|---|---|---|---|---|---|"]
    for mode, group in curves.groupby("mode", sort=False):
        refs = group[group["strategy"].isin(["pi-star-offline", "pessimism-only"])]
        for name, rows in refs.groupby("strategy"):
            mean, half = mean_ci(rows["score"])
            lines.append(f"| {mode} | *{name}* | {len(rows)} | {mean:.1f} ± {half:.1f} | "
                         f"{int((rows['score'] >= 80).sum())} | |")
        seeds = per_seed(group.drop(columns="mode"), epsilon=20)
        for name, rows in seeds.groupby("strategy"):
            mean, half = mean_ci(rows["final_score"])
            stays = mean_ci(rows["np_to_stay"])
            lines.append(f"| {mode} | {name} | {len(rows)} | {mean:.1f} ± {half:.1f} | "
                         f"{int((rows['final_score'] >= 80).sum())} | {stays[0]:.0f} ± {stays[1]:.0f} "
                         f"({rows['np_to_stay'].notna().sum()}/{len(rows)}) |")
    return "\n".join(lines)


if __name__ == "__main__":
    env, seeds = sys.argv[1], int(sys.argv[2])
    budget = int(sys.argv[3]) if len(sys.argv) > 3 else 160
    print(report(run(env, seeds, budget)))
