"""What one HalfCheetah trial costs on this machine: the gaussian fit, one SAC call, the rest of a
round, and each strategy's projected trial time, with queries of whole 1000-step episodes and of
``query_length``-step segments (not a test; run it niced on a busy machine).

    python benchmarks/halfcheetah_costs.py [--dataset medium] [--budget 30] [--batch-size 5]

Times a few hundred steps of each piece and projects them to the family's and the learner's
default step counts (``gaussian``: ``steps`` from scratch, ``refit_steps`` for PbOP; ``sb3-sac``:
``steps`` fresh, ``warm_steps`` warm). The fit is timed on the full dataset and on a tenth of its
episodes (the cost of a step depends on the data only through memory traffic). Needs the dataset
built in ``PBRL_BENCH_DATA``. Prints markdown tables of wall and CPU seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import pbrl_bench
from pbrl_bench import RewardEnsemble
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.evaluation import evaluate
from pbrl_bench.experiment.families import model_spec
from pbrl_bench.mdp.rollout import rollout_gym

TIMED_FIT_STEPS = 100
TIMED_SAC_STEPS = 1000


def seconds(fn) -> tuple[np.ndarray, object]:
    """``fn()``'s (wall, CPU) seconds as an array (so projections scale both) and its value. On a
    shared machine the CPU seconds are what the piece costs a core of its own."""
    start, cpu = time.perf_counter(), time.process_time()
    value = fn()
    return np.array([time.perf_counter() - start, time.process_time() - cpu]), value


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
    gym_env, length = env.make_for_models(), env.query_length
    segments = data.segments(length)
    n, labels = args.budget, np.random.default_rng(0).integers(0, 2, args.budget).astype(float)
    for suffix, horizon, pool in (("", env.horizon, data), ("_segments", length, segments)):
        t["simulate" + suffix], _ = seconds(
            lambda h=horizon: model.simulate(policy, 50, np.random.default_rng(0), horizon=h))
        t["true_rollouts" + suffix], _ = seconds(
            lambda h=horizon: rollout_gym([gym_env], policy, 50, h, np.random.default_rng(0)))
        pairs = pool.take(np.arange(2 * n))
        feats = env.features(pairs.observations[:, :-1], pairs.actions, pairs.observations[:, 1:])
        fresh = RewardEnsemble(env.feature_dim, kind="mlp", scale=env.r_max, seed=0)
        t["reward_fit" + suffix], _ = seconds(lambda f=feats, p=pairs, r=fresh: r.fit(
            f[:n], p.mask[:n], f[n:], p.mask[n:], labels, np.random.default_rng(0)))
    t["evaluation"], _ = seconds(lambda: evaluate(env, policy, np.random.default_rng(0)))

    labels_of = {
        "load": f"dataset load ({args.dataset})",
        "fit": f"gaussian fit, {len(data)} episodes, projected to {family.steps} steps",
        "fit_tenth": f"gaussian fit, {len(tenth)} episodes, projected to {family.steps} steps",
        "refit": f"gaussian refit ({family.refit_steps} steps, PbOP)",
        "fresh": f"sb3-sac fresh ({learner.steps} steps)", "warm": f"sb3-sac warm ({learner.warm_steps} steps)",
        "simulate": f"simulate 50 rollouts of {env.horizon} steps (sim-oprl, episodes)",
        "simulate_segments": f"simulate 50 rollouts of {length} steps (sim-oprl, segments)",
        "true_rollouts": f"true-env rollouts, 50 of {env.horizon} steps (pbop, episodes)",
        "true_rollouts_segments": f"true-env rollouts, 50 of {length} steps (pbop, segments)",
        "evaluation": f"evaluation ({env.evaluation_episodes} episodes)",
        "reward_fit": f"reward fit ({n} pairs of {env.horizon} steps)",
        "reward_fit_segments": f"reward fit ({n} pairs of {length} steps)",
    }
    print("| piece | wall s | CPU s |\n|---|---|---|")
    for key, label in labels_of.items():
        print(f"| {label} | {t[key][0]:.1f} | {t[key][1]:.1f} |")
    n_rounds = -(-args.budget // args.batch_size)
    print(f"\n| strategy | queries | one round, wall / CPU s | trial ({n} queries, {n_rounds} rounds of "
          f"{args.batch_size}; the first fit cached), wall / CPU s |\n|---|---|---|---|")
    for suffix, queries in (("", "episodes"), ("_segments", f"{length}-step segments")):
        base = t["reward_fit" + suffix] + t["warm"] + t["evaluation"]  # a reward refit and a checkpoint
        simulated = base + 5 * t["warm"]  # + the five candidate policies
        round_cost = {"oprl-uniform": base, "oprl-uncertainty": base,
                      "sim-oprl": simulated + t["simulate" + suffix],
                      "pbop": simulated + t["true_rollouts" + suffix] + t["refit"]}
        for name, cost in round_cost.items():
            first = t["fresh"] * (6 if name in ("sim-oprl", "pbop") else 1)  # fresh final (+ candidates)
            trial = t["load"] + first + t["evaluation"] + n_rounds * cost
            print(f"| {name} | {queries} | {cost[0]:.0f} / {cost[1]:.0f} | {trial[0]:.0f} / {trial[1]:.0f} |")


if __name__ == "__main__":
    main()
