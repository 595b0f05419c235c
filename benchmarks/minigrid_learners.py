"""MiniGrid-FourRooms: the factored transition model's accuracy, and factored-dp against sb3-ppo.

    python benchmarks/minigrid_learners.py [--timesteps 50000 200000] [--lambda-T 0 1 10]

Fits the suite's factored transition ensemble on the ``d4rl`` dataset (seed 0)
and reports its accuracy on held-out transitions (``d4rl`` seed 1 and
``expert`` seed 0) and on every (free cell, direction, goal, action) of the
true dynamics. Then, for the true reward minus ``λ_T·u_T`` (``pi-star-offline``'s
objective), times one ``optimize`` of each learner inside the learned model and
scores the policy by Monte Carlo in the true environment. Prints markdown tables.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import pbrl_bench
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.evaluation import evaluate, reference_values
from pbrl_bench_plugins.environments.minigrid_fourrooms import free_cells, step_compact
from pbrl_bench_plugins.models.factored import FactoredTransitionEnsemble
from pbrl_bench_plugins.models.factored_model import FactoredEnsembleModel


def true_dynamics_accuracy(model: FactoredEnsembleModel) -> dict[int, float]:
    """Per action, the fraction of valid grid states whose mode prediction is the true next state."""
    states, free = model.grid.states, free_cells()
    valid = free[states[:, 0], states[:, 1]] & free[states[:, 3], states[:, 4]]
    valid &= ~((states[:, 0] == states[:, 3]) & (states[:, 1] == states[:, 4]))
    states = states[valid]
    out = {}
    for action in range(model.n_actions):
        actions = np.full(len(states), action)
        moves, _ = model.ensemble.predict(states, actions)
        predicted = (states + moves.mean(axis=0).argmax(axis=-1) - 1) % model.ensemble.nvec
        out[action] = float((predicted == step_compact(states, actions, free)).all(axis=1).mean())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, nargs="+", default=[50_000, 200_000])
    parser.add_argument("--lambda-T", type=float, nargs="+", default=[0.0, 1.0, 10.0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = pbrl_bench.environments()["minigrid-fourrooms"]
    refs = reference_values(env)
    offline = load_offline(env, "d4rl", args.seed)
    start = time.perf_counter()
    ensemble = FactoredTransitionEnsemble(
        env.observation_space.nvec, 3, **env.defaults.model_options, seed=args.seed
    ).fit(offline)
    print(f"factored transition model fit on d4rl seed {args.seed}: {time.perf_counter() - start:.1f} s; "
          f"pi-star {refs.optimal:.4f}, random {refs.random:.4f} (Monte Carlo)\n")
    model = FactoredEnsembleModel(ensemble, offline, env.horizon, env.r_max, env.features, env.feature_of)
    print("| held-out data | transitions | next state right | end flag right |\n|---|---|---|---|")
    for variant, seed in (("d4rl", args.seed + 1), ("expert", args.seed)):
        acc = ensemble.accuracy(load_offline(env, variant, seed))
        print(f"| {variant} seed {seed} | {acc['transitions']} | {acc['next_obs']:.4f} | {acc['end']:.4f} |")
    true_acc = true_dynamics_accuracy(model)
    print("\nmode of T_hat = true next state over every valid (state, action): "
          + ", ".join(f"{name} {true_acc[a]:.4f}" for a, name in enumerate(("left", "right", "forward"))) + "\n")

    def true_reward(obs, actions, next_obs, t):
        return env.reward(obs, actions, next_obs, t=t)

    start = time.perf_counter()
    model.planning_tables(model.objective(base=true_reward))
    print(f"tabulating T_hat on the {model.grid.n_states}-state grid (once per model): "
          f"{time.perf_counter() - start:.1f} s\n")
    print("| λ_T | learner | timesteps | wall s | score | stderr |\n|---|---|---|---|---|---|")
    learners = [("factored-dp", {})] + [("sb3-ppo", {"total_timesteps": n}) for n in args.timesteps]
    for lam in args.lambda_T:
        objective = model.objective(base=true_reward, transition_coef=-lam)
        for name, params in learners:
            learner = registry.get("learner", name).factory(**params)
            start = time.perf_counter()
            policy = learner.optimize(model, objective, seed=args.seed)
            wall = time.perf_counter() - start
            result = evaluate(env, policy, np.random.default_rng(args.seed))
            se = 100 * result.stderr / (refs.optimal - refs.random)
            print(f"| {lam:g} | {name} | {params.get('total_timesteps', '-')} | {wall:.1f} | "
                  f"{refs.score(result.value):.1f} | {se:.1f} |", flush=True)


if __name__ == "__main__":
    main()
