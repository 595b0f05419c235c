"""What a reading does to one strategy: queried trajectories cut and why, N_p and final score.

    python benchmarks/readings_effect.py --env star-mdp --budget 60 --seeds 10 \
        --arm "feasible: sim-oprl oracle_cut=feasible" --arm "true-end: sim-oprl"
    python benchmarks/readings_effect.py --env gridworld --budget 160 --seeds 10 \
        --arm "per-batch: sim-oprl selection=per-batch" --arm "per-query: sim-oprl"  # both readings

Each ``--arm "LABEL: STRATEGY [KEY=VALUE]..."`` runs ``STRATEGY`` with those readings (a key
the harness or the environment offers as a reading) or strategy parameters (any other key),
on seeds ``0..--seeds-1``, one trial after the other in this process, with the references of
each seed under the same readings. Per arm it prints a markdown row: the share of queried
trajectories the true dynamics could not have produced (``infeasible``; strategies that
query the offline data have none), the share the oracle cut and why (``cut: infeasible``,
``cut: true end``), ``N_p`` to come within ``--epsilon`` of the seed's ``pi-star-offline``
(mean ± 1.96·sd/√n over the seeds that got there, ``k/n``), the mean number of distinct
trajectories per batch, and the final score (mean ± 1.96·sd/√n).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

import pbrl_bench
from pbrl_bench.experiment.readings import HARNESS_READINGS


def parse_arm(text: str, env_readings: set[str]) -> tuple[str, str, dict[str, str], dict[str, str]]:
    """``"LABEL: STRATEGY k=v ..."`` -> (label, strategy, readings, strategy_params)."""
    label, _, rest = text.partition(":")
    strategy, *pairs = rest.split()
    readings, params = {}, {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        (readings if key in HARNESS_READINGS or key in env_readings else params)[key] = value
    return label.strip(), strategy, readings, params


def mean_ci(values: list[float]) -> str:
    values = [v for v in values if np.isfinite(v)]
    if not values:
        return "–"
    half = 1.96 * np.std(values, ddof=1) / np.sqrt(len(values)) if len(values) > 1 else 0.0
    return f"{np.mean(values):.1f} ± {half:.1f}"


def arm_row(args, label: str, strategy: str, readings: dict, params: dict, folder: Path) -> dict:
    """Run one arm over the seeds; its row of the table."""
    infeasible = cut_bad = cut_end = sides = 0
    np_offline, finals, distinct = [], [], []
    base = dict(env=args.env, budget=args.budget, readings=readings)
    for seed in range(args.seeds):
        refs = pbrl_bench.run_trial(dict(base, strategy="references", kind="references", seed=seed))
        target = float(refs.set_index("strategy").loc["pi-star-offline", "score"]) - args.epsilon
        trial = folder / f"{label}-{seed}"
        curve = pbrl_bench.run_trial(dict(base, strategy=strategy, seed=seed, strategy_params=params),
                                     trial_dir=trial)
        hits = curve.loc[curve["score"] >= target, "n_prefs"]
        np_offline.append(float(hits.min()) if len(hits) else float("nan"))
        finals.append(float(curve["score"].iloc[-1]))
        queries = [json.loads(line) for line in (trial / "queries.jsonl").read_text().splitlines()]
        for side in ("first", "second"):
            sides += len(queries)
            infeasible += sum(q[f"{side}_infeasible"] is not None for q in queries)
            cut_bad += sum(str(q[f"{side}_cut"]).startswith("infeasible") for q in queries)
            cut_end += sum(str(q[f"{side}_cut"]).startswith("true end") for q in queries)
        for _, batch in pd.DataFrame(queries).groupby("round"):
            contents = {json.dumps(q[side]["observations"]) + json.dumps(q[side]["actions"])
                        for q in batch.to_dict("records") for side in ("first", "second")}
            distinct.append(len(contents))
    reached = [v for v in np_offline if np.isfinite(v)]
    return {"arm": label, "strategy": strategy, "readings": readings or "defaults", "params": params or "",
            "infeasible": f"{infeasible / sides:.0%}", "cut: infeasible": f"{cut_bad / sides:.0%}",
            "cut: true end": f"{cut_end / sides:.0%}",
            "N_p to offline − ε": f"{mean_ci(reached)} ({len(reached)}/{args.seeds})",
            "distinct per batch": f"{np.mean(distinct):.1f}", "final score": mean_ci(finals)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="star-mdp")
    parser.add_argument("--budget", type=int, default=60)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--epsilon", type=float, default=20.0)
    parser.add_argument("--arm", action="append", required=True)
    args = parser.parse_args()
    env_readings = set(pbrl_bench.environments()[args.env].readings)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for text in args.arm:
            rows.append(arm_row(args, *parse_arm(text, env_readings), Path(tmp)))
            print(f"done: {text}", flush=True)
    table = pd.DataFrame(rows)
    print(f"\n{args.env}, budget {args.budget}, seeds 0..{args.seeds - 1}, ε = {args.epsilon:g}\n")
    print("| " + " | ".join(table.columns) + " |\n|" + "---|" * len(table.columns))
    for row in table.astype(str).itertuples(index=False):
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
