"""What one HalfCheetah trial costs on this machine: the gaussian fit, one SAC call, the rest of a
round, and each strategy's projected trial time (not a test; run it niced on a busy machine).

    python benchmarks/halfcheetah_costs.py [--dataset medium] [--budget 30] [--batch-size 5]

Times a few hundred steps of each piece and projects them to the family's and the learner's
default step counts (``gaussian``: ``steps`` from scratch, ``refit_steps`` for PbOP; ``sb3-sac``:
``steps`` fresh, ``warm_steps`` warm). The fit is timed on the full dataset and on a tenth of its
episodes (the cost of a step depends on the data only through memory traffic). Needs the dataset
built in ``PBRL_BENCH_DATA``. Prints a markdown table of seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import pbrl_bench
from pbrl_bench import RewardEnsemble
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.evaluation import evaluate
from pbrl_bench.experiment.loop import model_spec
from pbrl_bench.mdp.rollout import rollout_gym
from pbrl_bench.run import registry

TIMED_FIT_STEPS = 100
TIMED_SAC_STEPS = 1000


def seconds(fn) -> tuple[float, object]:
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dataset", default="medium")
    parser.add_argument("--budget", type=int, default=30)
    parser.add_argument("--batch-size", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = registry.environment("halfcheetah")
    family_type, learner_type = pbrl_bench.model_families()["gaussian"], pbrl_bench.learners()["sb3-sac"]
    family, learner = family_type(), learner_type()
    load_s, data = seconds(lambda: load_offline(env, args.dataset, 0))
    spec, t = model_spec(env), {"load": load_s}
    tenth = data.take(np.arange(len(data) // 10))
    for key, part in (("fit", data), ("fit_tenth", tenth)):
        step_s, _ = seconds(lambda part=part: family_type(steps=TIMED_FIT_STEPS).fit(part, spec, seed=0))
        t[key] = step_s / TIMED_FIT_STEPS * family.steps
    t["refit"] = t["fit"] / family.steps * family.refit_steps
    model = family_type(steps=TIMED_FIT_STEPS).fit(data, spec, seed=0)

    rewards = RewardEnsemble(env.feature_dim, kind="mlp", scale=env.r_max, seed=0)
    objective = model.objective(rewards, member=0, transition_coef=-1.0)
    sac_s, policy = seconds(lambda: learner_type(steps=TIMED_SAC_STEPS).optimize(model, objective, seed=0))
    t["fresh"], t["warm"] = (sac_s / TIMED_SAC_STEPS * n for n in (learner.steps, learner.warm_steps))
    t["simulate"], _ = seconds(lambda: model.simulate(policy, 50, np.random.default_rng(0)))
    gym_env = env.make_for_models()
    t["true_rollouts"], _ = seconds(
        lambda: rollout_gym([gym_env], policy, 50, env.horizon, np.random.default_rng(0)))
    t["evaluation"], _ = seconds(lambda: evaluate(env, policy, np.random.default_rng(0)))
    pairs = data.take(np.arange(2 * args.budget))
    feats = env.features(pairs.observations[:, :-1], pairs.actions, pairs.observations[:, 1:])
    n, labels = args.budget, np.random.default_rng(0).integers(0, 2, args.budget).astype(float)
    t["reward_fit"], _ = seconds(lambda: rewards.fit(feats[:n], pairs.mask[:n], feats[n:], pairs.mask[n:], labels,
                                                     np.random.default_rng(0)))

    labels_of = {
        "load": f"dataset load ({args.dataset})",
        "fit": f"gaussian fit, {len(data)} episodes, projected to {family.steps} steps",
        "fit_tenth": f"gaussian fit, {len(tenth)} episodes, projected to {family.steps} steps",
        "refit": f"gaussian refit ({family.refit_steps} steps, PbOP)",
        "fresh": f"sb3-sac fresh ({learner.steps} steps)", "warm": f"sb3-sac warm ({learner.warm_steps} steps)",
        "simulate": "simulate 50 rollouts of 1000 steps (sim-oprl)",
        "true_rollouts": "true-env rollouts, 50 episodes (pbop)",
        "evaluation": f"evaluation ({env.evaluation_episodes} episodes)",
        "reward_fit": f"reward fit ({args.budget} pairs of 1000 steps)",
    }
    print("| piece | seconds |\n|---|---|")
    for key, label in labels_of.items():
        print(f"| {label} | {t[key]:.1f} |")
    base = t["reward_fit"] + t["warm"] + t["evaluation"]  # a reward refit and a checkpoint
    simulated = base + 5 * t["warm"]  # + the five candidate policies
    round_cost = {"oprl-uniform": base, "oprl-uncertainty": base, "sim-oprl": simulated + t["simulate"],
                  "pbop": simulated + t["true_rollouts"] + t["refit"]}
    n_rounds = -(-args.budget // args.batch_size)
    print(f"\n| strategy | one round | trial ({args.budget} queries, {n_rounds} rounds of {args.batch_size};"
          " the first fit cached) |\n|---|---|---|")
    for name, cost in round_cost.items():
        first = t["fresh"] * (6 if name in ("sim-oprl", "pbop") else 1)  # fresh final (+ candidates)
        print(f"| {name} | {cost:.0f} | {t['load'] + first + t['evaluation'] + n_rounds * cost:.0f} |")


if __name__ == "__main__":
    main()
