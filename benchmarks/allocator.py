"""One trial under glibc's own ``malloc`` thresholds and under ``PBRL_BENCH_MALLOC=keep``, paired.

Usage: ``python benchmarks/allocator.py [ENV:STRATEGY:BUDGET[:KEY=VALUE,...] ...]`` (default:
the trials of ``TRIALS``). Each trial runs twice in a fresh process, once per mode, seed 0,
in a thread and sealed as ``run`` runs it (the mode reaches the sealed worker too), with a fresh fit cache (the
transition model is fitted, not read back) and the datasets of ``PBRL_BENCH_DATA``. Prints, per
trial and mode, the wall time (s), the peak resident memory (MiB) of the trial's process (not
of its sealed worker) and a hash of the curve; the two hashes must be equal, since the mode
changes where tensors live, not what is computed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from trial_profile import parse  # benchmarks/ is the script's folder, so on sys.path

TRIAL = """
import hashlib, json, resource, sys, threading, time
import ray.tune  # noqa: F401  (a Ray worker has it imported)
import pbrl_bench
from pbrl_bench.models.allocator import keep_freed_memory
keep_freed_memory()  # as a Ray worker started with run's environment has it
start = time.perf_counter()
curves = []
trial = threading.Thread(target=lambda: curves.append(pbrl_bench.run_trial(json.loads(sys.argv[1]), sealed=True)))
trial.start(); trial.join()  # in a thread of its own, as Ray Tune runs a trial
curve = curves[0]
print(json.dumps({"time_s": round(time.perf_counter() - start, 1),
                  "peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
                  "curve": hashlib.sha256(curve.to_csv(index=False).encode()).hexdigest()[:16]}))
"""
TRIALS = ("sepsis:pbop:200:batch_size=100,eval_pairs=50", "sepsis:sim-oprl:100",
          "gridworld:sim-oprl:40", "minigrid-fourrooms:pbop:20:dataset=d4rl,batch_size=10")


def config_of(spec: str) -> dict:
    env, strategy, budget, *rest = spec.split(":")
    extra = dict(item.split("=", 1) for item in rest[0].split(",")) if rest else {}
    return {"env": env, "strategy": strategy, "budget": int(budget), "seed": 0,
            **{key: parse(value) for key, value in extra.items()}}


def measure(config: dict, mode: str) -> dict:
    from pbrl_bench.api import registry
    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.experiment.datasets import data_dir, ensure_dataset

    trial = TrialConfig.from_dict(config)
    ensure_dataset(registry.environment(trial.env), trial.dataset, trial.seed)  # built once, outside the timing
    with tempfile.TemporaryDirectory() as fresh:  # datasets shared, no cached fits
        (Path(fresh) / "pbrl-bench").symlink_to(data_dir() / "pbrl-bench")
        done = subprocess.run([sys.executable, "-c", TRIAL, json.dumps(config)], capture_output=True, text=True,
                              env={**os.environ, "PBRL_BENCH_DATA": fresh, "PBRL_BENCH_MALLOC": mode})
    if done.returncode != 0:
        return {"outcome": done.stderr.strip().splitlines()[-1]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(specs: list[str]) -> None:
    for spec in specs or TRIALS:
        config = config_of(spec)
        rows = {mode: measure(config, mode) for mode in ("system", "keep")}
        rows["same_curve"] = rows["system"].get("curve") == rows["keep"].get("curve")  # type: ignore[assignment]
        print(json.dumps({"trial": spec, **rows}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
