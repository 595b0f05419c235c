"""What PbOP's true-environment rollouts look like, round by round, on one seed.

Usage: ``python benchmarks/pbop_rollouts.py ENV DATASET BUDGET SEED [BONUS]`` (BONUS: PbOP's
``bonus`` strategy parameter; default the trial's ``λ_T``), e.g. ``sepsis paper 500 0 0.01``.

Runs one PbOP trial with the suite defaults and prints, after each round: the mean true return
of the round's rollouts and their mean length, the share of the asked pairs whose two true
returns tie, and the score of ``π*_offline`` planned in PbOP's refit model (the true reward,
``−λ_T·u_T``), which tells whether the refits keep the model sound. Then the offline data's
mean true return, for comparison, and the trial's curve.
"""

from __future__ import annotations

import sys

import numpy as np

import pbrl_bench
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.evaluation import evaluate, reference_values, true_returns
from pbrl_bench.trial.loop import _true_reward
from pbrl_bench_plugins.strategies.pbop import PbOP


def main(env_name: str, dataset: str, budget: int, seed: int, bonus: float | None) -> None:
    env = registry.environment(env_name)
    refs = reference_values(env)
    rng = np.random.default_rng(seed)
    print("| N_p | rollouts' mean true return | mean length | pairs tied | π*_offline in the refit model |")
    print("|---|---|---|---|---|")

    class Measured(PbOP):
        def select(self, context, n_pairs):
            pairs = super().select(context, n_pairs)
            rollouts = self._round_rollouts
            returns = np.concatenate([true_returns(env, r) for r in rollouts])
            lengths = np.concatenate([r.lengths for r in rollouts])
            tied = np.mean(true_returns(env, pairs.first) == true_returns(env, pairs.second))
            objective = context.model.objective(base=_true_reward(env), transition_coef=-context.lambda_T)
            star = context.learner.optimize(context.model, objective, seed=seed)
            score = refs.score(evaluate(env, star, rng).value)
            print(f"| {context.n_queries + n_pairs} | {returns.mean():+.2f} | {lengths.mean():.1f} | "
                  f"{tied:.2f} | {score:.1f} |", flush=True)
            return pairs

    params = {} if bonus is None else {"bonus": bonus}
    curve = pbrl_bench.run_trial({"env": env_name, "dataset": dataset, "strategy": "pbop", "budget": budget,
                                  "seed": seed, "strategy_params": params}, plugins={"strategy": Measured})
    offline = load_offline(env, dataset, seed)
    print(f"\noffline data: mean true return {true_returns(env, offline).mean():+.2f}, "
          f"mean length {offline.lengths.mean():.1f}")
    print("\n" + curve[["n_prefs", "score"]].round(1).T.to_string())


if __name__ == "__main__":
    bonus = float(sys.argv[5]) if len(sys.argv) > 5 else None
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), bonus)
