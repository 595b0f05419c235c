"""Checkpoint-to-checkpoint stability of the final-policy score under each reward-refit mode.

    python benchmarks/reward_refits.py --seeds 6 --modes restart warm
    python benchmarks/reward_refits.py --env star-mdp --budget 60 --strategies sim-oprl oprl-uniform
    python benchmarks/reward_refits.py --first-seed 6 --seeds 14 --strategies sim-oprl --csv per_seed.csv

Runs ``pbrl_bench.run_trial`` in this process, one trial after the other, for
every (mode, strategy, seed) and prints a markdown table per strategy and
mode: the number of checkpoint-to-checkpoint score changes larger than
``--jump`` points (summed over the seeds), the mean of ``|Δ score|`` between
consecutive checkpoints, the final score (mean ± 1.96·sd/√n) and the ``N_p``
from which the score reaches ``--target`` and stays there to the end of the
budget (mean ± 1.96·sd/√n over the seeds that got there, ``k/n`` of them).

Modes (``--modes``): ``restart`` (every refit starts from the members'
initialisation on a new bootstrap of all preferences), ``warm`` (each refit
continues from the previous parameters; each preference's per-member bootstrap
weight is drawn once when it arrives), ``fixed`` (weights drawn once as for
``warm``, every refit from the initialisation), or ``default`` (whatever
``RewardEnsemble`` does when the loop constructs it with no ``refit``
argument). The mode reaches the loop by replacing the ``RewardEnsemble``
name the loop constructs from with one that passes ``refit=mode``; nothing
else of the trial changes, so the same seed gives the same offline data,
transition model and oracle stream in every mode.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from typing import cast
from unittest import mock

import numpy as np
import pandas as pd

import pbrl_bench
import pbrl_bench.trial.loop as loop
from pbrl_bench.models.reward import RefitMode, RewardEnsemble
from pbrl_bench.report.leaderboard import first_staying, mean_ci

MODES = ("restart", "fixed", "warm", "default")


def run(env: str, dataset: str, budget: int, strategy: str, seed: int, mode: str) -> pd.DataFrame:
    config = {"env": env, "dataset": dataset, "budget": budget, "labeller": "bradley-terry",
              "learner": "tabular-dp", "strategy": strategy, "seed": seed}
    if mode == "default":
        return pbrl_bench.run_trial(config)
    with mock.patch.object(loop, "RewardEnsemble", functools.partial(RewardEnsemble, refit=cast(RefitMode, mode))):
        return pbrl_bench.run_trial(config)


def summarise(curves: pd.DataFrame, jump: float, target: float) -> pd.DataFrame:
    rows = []
    for (strategy, mode), group in curves.groupby(["strategy", "mode"], sort=False):
        jumps, steps, finals, stays = 0, [], [], []
        for _, curve in group.groupby("seed"):
            curve = curve.sort_values("n_prefs")
            delta = np.abs(np.diff(curve["score"].to_numpy()))
            jumps += int((delta > jump).sum())
            steps.append(delta.mean())
            finals.append(float(curve["score"].iloc[-1]))
            stays.append(first_staying(curve, target))
        final, final_ci = mean_ci(pd.Series(finals))
        stay = pd.Series(stays).dropna()
        stay_mean, stay_ci = mean_ci(stay)
        rows.append({
            "strategy": strategy, "mode": mode, "seeds": len(finals), f"jumps>{jump:g}": jumps,
            "mean |Δ|": f"{np.mean(steps):.1f}", "final": f"{final:.1f} ± {final_ci:.1f}",
            f"N_p stays ≥ {target:g}": (f"{stay_mean:.0f} ± {stay_ci:.0f} ({len(stay)}/{len(finals)})"
                                       if len(stay) else f"✗ (0/{len(finals)})"),
        })
    return pd.DataFrame(rows)


def print_markdown(table: pd.DataFrame) -> None:
    print("| " + " | ".join(map(str, table.columns)) + " |")
    print("|" + "---|" * len(table.columns))
    for row in table.itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="gridworld")
    parser.add_argument("--dataset", default="paper")
    parser.add_argument("--budget", type=int, default=160)
    parser.add_argument("--strategies", nargs="+", default=["sim-oprl", "oprl-uncertainty", "oprl-uniform"])
    parser.add_argument("--seeds", type=int, default=6, help="number of seeds, from --first-seed on")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--modes", nargs="+", choices=MODES, default=["restart", "warm"])
    parser.add_argument("--jump", type=float, default=40.0)
    parser.add_argument("--target", type=float, default=80.0)
    parser.add_argument("--csv", help="also write every checkpoint (with its mode) to this file")
    args = parser.parse_args(argv)

    frames = []
    start = time.process_time()
    for mode in args.modes:
        for strategy in args.strategies:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                curve = run(args.env, args.dataset, args.budget, strategy, seed, mode)
                frames.append(curve.assign(mode=mode))
                finals = f"{curve['score'].iloc[-1]:6.1f}"
                print(f"# {mode:8s} {strategy:17s} seed {seed:2d} final {finals}", file=sys.stderr, flush=True)
    curves = pd.concat(frames, ignore_index=True)
    if args.csv:
        curves.to_csv(args.csv, index=False)
    seeds = f"{args.first_seed}..{args.first_seed + args.seeds - 1}"
    print(f"{args.env} ({args.dataset}), budget {args.budget}, seeds {seeds}, "
          f"CPU {time.process_time() - start:.0f} s\n")
    print_markdown(summarise(curves, args.jump, args.target))


if __name__ == "__main__":
    main(sys.argv[1:])
