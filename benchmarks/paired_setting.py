"""One trial setting at two values, on the same seeds, in one invocation.

Usage: ``python benchmarks/paired_setting.py ENV SEEDS BUDGET SETTING A B [WORKERS [STRATEGIES]]``
(STRATEGIES comma-separated, default the three below), e.g.
``sepsis 6 500 termination end absorb 2`` or ``sepsis 6 500 lambda_R 1 0.1``; or
``python benchmarks/paired_setting.py FILE.csv`` to report an earlier invocation's curves again.

Runs the references and the offline strategies below on seeds ``0..SEEDS-1`` with ``SETTING``
(a trial field such as ``termination``, ``lambda_R``, ``reward_model``) at ``A`` and at ``B``,
each trial in a worker process. Prints per strategy the final score at each value (mean ±
1.96·sd/√n), the per-seed difference B − A with its 95% bootstrap CI, and the mean curve;
writes every curve to ``paired-ENV-SETTING.csv``.
"""

from __future__ import annotations

import sys
from multiprocessing import Pool

import numpy as np
import pandas as pd
import yaml

import pbrl_bench
from pbrl_bench.report.leaderboard import bootstrap_ci, mean_ci

STRATEGIES = ("sim-oprl", "oprl-uncertainty", "oprl-uniform")


def trial(args: tuple[str, str, int, int, str, object]) -> pd.DataFrame:
    env, strategy, seed, budget, setting, value = args
    config = {"env": env, "strategy": strategy, "budget": budget, "seed": seed, setting: value,
              "kind": "references" if strategy == "references" else "elicitation"}
    return pbrl_bench.run_trial(config).assign(value=str(value))


def report(curves: pd.DataFrame) -> str:
    a, b = list(dict.fromkeys(curves["value"].astype(str)))
    refs = curves[curves["strategy"].isin(["pi-star-offline", "pessimism-only"])]
    lines = [f"{name} at {v}: {mean_ci(rows['score'])[0]:.1f} ± {mean_ci(rows['score'])[1]:.1f}"
             for (name, v), rows in refs.groupby(["strategy", "value"])]
    lines += ["", f"| strategy | {a} | {b} | {b} − {a} [95% CI] |", "|---|---|---|---|"]
    rng = np.random.default_rng(0)
    runs = curves[~curves["strategy"].isin(["pi-star", "pi-star-offline", "random", "pessimism-only"])]
    for name, rows in runs.groupby("strategy"):
        final = rows.sort_values("n_prefs").groupby(["value", "seed"])["score"].last().unstack("value")
        cells = [f"{m:.1f} ± {h:.1f}" for m, h in (mean_ci(final[v]) for v in (a, b))]
        diff, low, high = bootstrap_ci((final[b] - final[a]).to_numpy(), rng)
        lines.append(f"| {name} | {cells[0]} | {cells[1]} | {diff:+.1f} [{low:+.1f}, {high:+.1f}] |")
    mean = runs.groupby(["strategy", "value", "n_prefs"])["score"].mean().unstack("n_prefs").round(1)
    return "\n".join([*lines, "", "Mean score per N_p:", "", mean.to_string()])


if __name__ == "__main__":
    if sys.argv[1].endswith(".csv"):
        print(report(pd.read_csv(sys.argv[1], dtype={"value": str})))
        sys.exit()
    env, n_seeds, budget, setting = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    values = [yaml.safe_load(v) for v in sys.argv[5:7]]
    workers = int(sys.argv[7]) if len(sys.argv) > 7 else 2
    strategies = sys.argv[8].split(",") if len(sys.argv) > 8 else list(STRATEGIES)
    jobs = [(env, s, seed, budget, setting, v) for v in values
            for s in ("references", *strategies) for seed in range(n_seeds)]
    with Pool(workers) as pool:
        curves = pd.concat(pool.map(trial, jobs, chunksize=1), ignore_index=True)
    curves.to_csv(f"paired-{env}-{setting}.csv", index=False)
    print(report(curves))
