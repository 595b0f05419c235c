"""Peak resident memory of one trial per environment: the figures ``trial_memory_mb`` declares.

Usage: ``python benchmarks/trial_memory.py [ENV[:DATASET]...]`` (default: every first-party
environment on its paper dataset, seed 0).

Each trial runs in a fresh process that first imports Ray Tune, as a Ray worker does, with the
environment's datasets read from ``PBRL_BENCH_DATA`` and a fresh fit cache, so the transition
model is fitted, not read back. Two trials per environment: Sim-OPRL with one batch of
queries (its simulated rollouts are the largest a strategy makes) and the ``references``
trial; the figure is the larger peak (``ru_maxrss``) of the two.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TRIAL = """
import json, resource, sys, time
import ray.tune  # noqa: F401  (a Ray worker has it imported)
import pbrl_bench
config = json.loads(sys.argv[1])
start = time.perf_counter()
try:
    pbrl_bench.run_trial(config)
    outcome = "finished"
except Exception as exc:
    outcome = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
print(json.dumps({"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "time_s": round(time.perf_counter() - start, 1), "outcome": outcome}))
"""
PAPER = {"star-mdp": "paper", "gridworld": "paper", "sepsis": "paper", "minigrid-fourrooms": "d4rl",
         "halfcheetah": "medium"}


def measure(env: str, dataset: str) -> dict:
    import pbrl_bench
    from pbrl_bench.experiment.datasets import data_dir
    from pbrl_bench.experiment.defaults import setting

    batch = setting("batch_size", None, pbrl_bench.environments()[env])
    rows = {}
    with tempfile.TemporaryDirectory() as fresh:  # datasets shared, no cached fits
        (Path(fresh) / "pbrl-bench").symlink_to(data_dir() / "pbrl-bench")
        for strategy, kind in (("sim-oprl", "elicitation"), ("references", "references")):
            config = {"env": env, "dataset": dataset, "strategy": strategy, "kind": kind, "budget": batch}
            done = subprocess.run([sys.executable, "-c", TRIAL, json.dumps(config)], capture_output=True,
                                  text=True, env={**os.environ, "PBRL_BENCH_DATA": fresh})
            rows[strategy] = json.loads(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else {
                "outcome": done.stderr.strip().splitlines()[-1]}
    return {"env": env, "dataset": dataset, **rows}


def main(argv: list[str]) -> None:
    targets = [a.partition(":")[::2] for a in argv] or list(PAPER.items())
    for env, dataset in targets:
        print(json.dumps(measure(env, dataset or PAPER[env])), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
