"""How far the labeller's HalfCheetah reward, computed from observations and actions, is from the
simulator's recorded one, per step and per ``query_length``-step segment (not a test).

    python benchmarks/halfcheetah_reward_error.py [--datasets random medium] [--seed 0]

The simulator pays the x displacement over a step; the observation omits x, so the environment's
``reward`` uses the mean of the forward velocities at both ends of the step (docs/environments.md).
Reads the stored rewards of the built datasets in ``PBRL_BENCH_DATA`` (ground truth: only a
benchmark does this). Prints a markdown table of absolute errors.
"""

from __future__ import annotations

import argparse

import numpy as np

from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import ensure_dataset


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--datasets", nargs="+", default=["random", "medium"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = registry.environment("halfcheetah")
    length = env.query_length
    assert length is not None
    print(f"| data | steps | mean step error | max step error | mean {length}-step error | max {length}-step "
          f"error | mean absolute {length}-step return |\n|---|---|---|---|---|---|---|")
    for variant in args.datasets:
        steps, segments, returns = [], [], []
        for episode in ensure_dataset(env, variant, args.seed).iterate_episodes():
            obs, actions, recorded = episode.observations, episode.actions, np.asarray(episode.rewards)
            error = env.reward(obs[:-1], actions, obs[1:]) - recorded
            steps.append(np.abs(error))
            cut = len(error) // length * length
            segments.append(np.abs(error[:cut].reshape(-1, length).sum(axis=1)))
            returns.append(np.abs(recorded[:cut].reshape(-1, length).sum(axis=1)))
        s, g, r = (np.concatenate(x) for x in (steps, segments, returns))
        print(f"| `{variant}` | {len(s)} | {s.mean():.3f} | {s.max():.3f} | {g.mean():.3f} | {g.max():.3f} "
              f"| {r.mean():.1f} |")


if __name__ == "__main__":
    main()
