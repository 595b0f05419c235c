"""MiniGrid: does the learned model end episodes at the goal, and what does the oracle pay?

Usage: ``python benchmarks/minigrid_goal.py [SEED] [BUDGET]`` (defaults 0 and 30).

1. Fits the ``paper-minigrid`` transition model (the environment's default family and
   options) on ``d4rl`` seed SEED and reports its mean end probability on the data's
   goal-reaching transitions and elsewhere, and ``u_T`` on both.
2. Runs one Sim-OPRL trial of BUDGET queries and reports, over its simulated query
   trajectories, the fraction the oracle cut (at the goal or at an infeasible step), the
   largest return it paid (a real return is below 1), and how often the label agrees
   with the true order when the returns differ.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pbrl_bench
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.families import model_spec
from pbrl_bench_plugins.models.factored import transitions_of


def model_report(seed: int) -> dict[str, float]:
    env = pbrl_bench.environments()["minigrid-fourrooms"]
    family = pbrl_bench.model_families()[env.defaults.transition_model]()
    offline = load_offline(env, "d4rl", seed)
    start = time.perf_counter()
    model = family.fit(offline, model_spec(env), seed=seed)
    obs, actions, _, ends = transitions_of(offline)
    _, end_p = model.ensemble.predict(obs, actions)
    u = model.u_T(obs, actions)
    mean_end = end_p.mean(axis=0)
    return {"fit_s": round(time.perf_counter() - start, 1), "goal_transitions": int(ends.sum()),
            "end_p_at_goal": float(mean_end[ends].mean()), "end_p_elsewhere": float(mean_end[~ends].mean()),
            "u_T_at_goal": float(u[ends].mean()), "u_T_elsewhere": float(u[~ends].mean())}


def trial_report(seed: int, budget: int) -> dict[str, float]:
    config = {"env": "minigrid-fourrooms", "dataset": "d4rl", "strategy": "sim-oprl", "budget": budget,
              "seed": seed, "learner": "factored-dp", "labeller": "bradley-terry"}
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        curve = pbrl_bench.run_trial(config, trial_dir=out)
        queries = [json.loads(line) for line in Path(out, "queries.jsonl").read_text().splitlines()]
    sides = [(q[f"{side}_return"], q[f"{side}_cut"]) for q in queries for side in ("first", "second")
             if q[f"{side}_source"] == "simulated"]
    returns = np.array([r for r, _ in sides])
    differ = [q for q in queries if q["first_return"] != q["second_return"]]
    agree = np.mean([(q["first_return"] > q["second_return"]) == (q["label"] == 1) for q in differ])
    return {"trial_s": round(time.perf_counter() - start, 1), "simulated": len(sides),
            "cut": float(np.mean([c is not None for _, c in sides])),
            "cut_at_goal": float(np.mean([c is not None and c.startswith("true end") for _, c in sides])),
            "return_above_1": float((returns > 1).mean()), "max_return": float(returns.max()),
            "label_agrees": float(agree), "final_score": float(curve["score"].iloc[-1])}


if __name__ == "__main__":
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    budget = int(sys.argv[2]) if len(sys.argv) > 2 else 30
    report = {"seed": seed, "model": model_report(seed), "sim-oprl": trial_report(seed, budget)}
    print(json.dumps(report, indent=1))
