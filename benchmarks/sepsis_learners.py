"""tabular-dp against sb3-ppo as the final-policy learner on Sepsis.

    python benchmarks/sepsis_learners.py [--timesteps 20000 100000] [--transition-model mlp]

Fits the transition ensemble on the ``paper`` dataset (seed 0; cached beside the datasets, so
a second run skips the fit), then, for the
true reward with and without the ``−λ_T·u_T`` penalty (``pi-star-offline``'s
objective and the unpenalised one), times one ``optimize`` of each learner and
evaluates the policy exactly: its value in the learned model (what the learner
optimised), its true value and its 0–100 score. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import time

import torch

import pbrl_bench
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import data_dir, load_offline
from pbrl_bench.experiment.evaluation import reference_values
from pbrl_bench.mdp.tabular import policy_value
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
from pbrl_bench_plugins.models.tabular_model import EnsembleMeanModel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, nargs="+", default=[20_000])
    parser.add_argument("--transition-model", default="mlp")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = pbrl_bench.environments()["sepsis"]
    mdp, refs = env.tabular_mdp(), reference_values(env)
    offline = load_offline(env, "paper", args.seed)
    start = time.perf_counter()
    ensemble = TabularTransitionEnsemble(mdp.n_states, mdp.n_actions, kind=args.transition_model,
                                         seed=args.seed).fit(offline, cache_dir=data_dir() / "models")
    print(f"transition model {args.transition_model!r} fit: {time.perf_counter() - start:.1f} s; "
          f"pi-star {refs.optimal:.4f}, random {refs.random:.4f}\n")
    model = EnsembleMeanModel(ensemble, env.horizon, env.r_max, env.features, env.feature_of)
    true_r = pbrl_bench.TrueReward(step=env.reward, table=mdp.expected_reward(model.P))
    objectives = {
        "true R": model.objective(base=true_r),
        "true R - λ_T·u_T": model.objective(base=true_r, transition_coef=-env.defaults.lambda_T),
    }
    learners = [("tabular-dp", {})] + [("sb3-ppo", {"total_timesteps": n}) for n in args.timesteps]
    print("| objective | learner | timesteps | wall s | value in model | true value | score |")
    print("|---|---|---|---|---|---|---|")
    for label, objective in objectives.items():
        learned = model.as_mdp(objective)
        for name, params in learners:
            learner = registry.get("learner", name).factory(**params)
            start = time.perf_counter()
            policy = learner.optimize(model, objective, seed=args.seed)
            wall = time.perf_counter() - start
            in_model = policy_value(learned, policy.probs)
            true_value = policy_value(mdp, policy.probs)
            print(f"| {label} | {name} | {params.get('total_timesteps', '-')} | {wall:.1f} | "
                  f"{in_model:.4f} | {true_value:.4f} | {refs.score(true_value):.1f} |", flush=True)


if __name__ == "__main__":
    main()
