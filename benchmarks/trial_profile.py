"""Where one trial's time goes: its parts' cumulative seconds under cProfile.

Usage: ``python benchmarks/trial_profile.py ENV STRATEGY BUDGET [KEY=VALUE ...]``, e.g.
``sepsis pbop 100 batch_size=100 eval_pairs=50`` (each KEY=VALUE a trial field; numbers are
read as numbers). The trial runs in this process, unsealed (a sealed worker's calls would run
in another process, out of the profiler's sight), seed 0, the environment's defaults otherwise.

Prints a markdown table of the parts below, each the cumulative time of the functions named,
and its share of the trial. Parts nest (a refit is inside a transition fit, a candidate
policy's planning inside ``select``), so the shares do not add up to 100 %.
"""

from __future__ import annotations

import cProfile
import pstats
import sys
import time

import pbrl_bench

PARTS = {
    "dataset load": [("experiment/datasets.py", "load_offline")],
    "transition fits (first and refits)": [("trial/loop.py", "fit")],
    "of which refits (PbOP)": [("experiment/context.py", "add_experience")],
    "reward fits": [("experiment/strategy_side.py", "_fit")],
    "select (the strategy's queries)": [("experiment/strategy_side.py", "select")],
    "learner: every optimize": [("experiment/context.py", "optimize")],
    "simulated rollouts (learned model)": [("experiment/context.py", "simulate")],
    "true-environment rollouts": [("experiment/context.py", "_roll")],
    "evaluation of the reported policy": [("experiment/evaluation.py", "evaluate")],
    "model-accuracy probe": [("experiment/accuracy.py", "transitions"), ("experiment/accuracy.py", "preferences")],
}


def parse(value: str) -> object:
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def main(env: str, strategy: str, budget: int, extra: dict[str, object]) -> None:
    config = {"env": env, "strategy": strategy, "budget": budget, "seed": 0, **extra}
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    pbrl_bench.run_trial(config)
    profile.disable()
    total = time.perf_counter() - start
    stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
    print(f"`{' '.join(sys.argv[1:])}`: {total:.1f} s in all\n")
    print("| part | s | share |\n|---|---|---|")
    for part, functions in PARTS.items():
        seconds = sum(entry[3] for (path, _, name), entry in stats.items()
                      if any(path.endswith(f) and name == fn for f, fn in functions))
        print(f"| {part} | {seconds:.1f} | {seconds / total:.0%} |")


if __name__ == "__main__":
    fields = dict(arg.split("=", 1) for arg in sys.argv[4:])
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), {k: parse(v) for k, v in fields.items()})
