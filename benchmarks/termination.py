"""Termination read as an end or as an absorbing state (``termination``), on the same seeds.

Usage: ``python benchmarks/termination.py ENV SEEDS BUDGET [WORKERS]`` (e.g. ``sepsis 6 500 2``).

Runs in one invocation, for ``termination: end`` and ``termination: absorb``, the references
and the offline strategies below on seeds ``0..SEEDS-1`` (each trial in a worker process).
Prints per strategy and mode the final score (mean ± 1.96·sd/√n) and the per-seed difference
absorb − end with its 95% bootstrap CI; writes every curve to ``termination-ENV.csv``.
The references do not depend on the mode (they plan with the true reward or none) and run once.
"""

from __future__ import annotations

import sys
from multiprocessing import Pool

import numpy as np
import pandas as pd

import pbrl_bench
from pbrl_bench.report.leaderboard import bootstrap_ci, mean_ci, per_seed

STRATEGIES = ("sim-oprl", "oprl-uncertainty", "oprl-uniform")
MODES = ("end", "absorb")


def trial(args: tuple[str, str, int, int, str]) -> pd.DataFrame:
    env, strategy, seed, budget, mode = args
    config = {"env": env, "strategy": strategy, "budget": budget, "seed": seed, "termination": mode,
              "kind": "references" if strategy == "references" else "elicitation"}
    return pbrl_bench.run_trial(config)


def report(curves: pd.DataFrame) -> str:
    seeds = per_seed(curves, epsilon=20)
    refs = curves[curves["strategy"] == "pi-star-offline"].drop_duplicates(["seed"])
    mean, half = mean_ci(refs["score"])
    lines = [f"pi-star-offline (either mode): {mean:.1f} ± {half:.1f}", "",
             "| strategy | end | absorb | absorb − end [95% CI] |", "|---|---|---|---|"]
    rng = np.random.default_rng(0)
    for name, rows in seeds.groupby("strategy"):
        table = rows.pivot_table(index="seed", columns="termination", values="final_score")
        cells = [f"{m:.1f} ± {h:.1f}" for m, h in (mean_ci(table[mode]) for mode in MODES)]
        diff, low, high = bootstrap_ci((table["absorb"] - table["end"]).to_numpy(), rng)
        lines.append(f"| {name} | {cells[0]} | {cells[1]} | {diff:+.1f} [{low:+.1f}, {high:+.1f}] |")
    return "\n".join(lines)


if __name__ == "__main__":
    env, n_seeds, budget = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    workers = int(sys.argv[4]) if len(sys.argv) > 4 else 2
    jobs = [(env, "references", seed, budget, "end") for seed in range(n_seeds)]
    jobs += [(env, s, seed, budget, mode) for s in STRATEGIES for mode in MODES for seed in range(n_seeds)]
    with Pool(workers) as pool:
        curves = pd.concat(pool.map(trial, jobs, chunksize=1), ignore_index=True)
    refs = curves[curves["termination"] == "end"]
    refs = refs[refs["strategy"].isin(["pi-star", "pi-star-offline", "random", "pessimism-only"])]
    curves = pd.concat([curves, refs.assign(termination="absorb")], ignore_index=True)
    curves.to_csv(f"termination-{env}.csv", index=False)
    print(report(curves))
