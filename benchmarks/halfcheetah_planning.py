"""Where HalfCheetah's ``pi-star-offline`` loses its return: SAC in the learned model against the
same SAC scheme in the true dynamics (not a test; minutes of CPU per run).

    python benchmarks/halfcheetah_planning.py [--dataset random] [--steps 30000] [--rollout 5]
        [--lambda-T 0.5] [--fit-steps 4000] [--real-ratio 0] [--true-dynamics] [--seed 0]

Trains ``sb3-sac`` (100 branches of ``--rollout`` steps from the data's observations, one
gradient step per transition) for the true reward − ``λ_T·u_T`` in the ``gaussian`` model fit on
the dataset of ``--seed``, which also seeds the fit and SAC (``--fit-steps`` Adam steps per
member; ``--real-ratio``: MOPO's share of each SAC batch drawn from the data's own transitions),
or, with ``--true-dynamics``, for the true reward in MuJoCo itself: each branch is put back into
the simulator from its observation (``set_state``; the x position, which the observation lacks,
does not change the dynamics).
Prints the policy's true return over 5 episodes (mean ± standard error, D4RL score) and, for the
model, its return by the true reward over 5 rollouts of 1000 steps in ``T̂``. Needs the dataset
built in ``PBRL_BENCH_DATA``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch

import pbrl_bench
from pbrl_bench import Objective
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import data_dir, load_offline
from pbrl_bench.experiment.evaluation import evaluate
from pbrl_bench.experiment.families import model_spec
from pbrl_bench_plugins.learners.box_vec_env import BoxModelVecEnv, SACPolicy

EPISODES = 5


class TrueDynamics:
    """The part of a ``BoxModel`` that ``BoxModelVecEnv`` steps, run by MuJoCo: one simulator per
    branch, put back at each observation before its step."""

    def __init__(self, states: np.ndarray, action_space: gym.spaces.Box, n: int):
        self.states, self.action_space = states, action_space
        self.sims = [gym.make("HalfCheetah-v5").unwrapped for _ in range(n)]
        for sim in self.sims:
            sim.reset(seed=0)

    def branch_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.states[rng.integers(len(self.states), size=n)]

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
        nxt = np.empty_like(obs)
        for i, (o, a) in enumerate(zip(obs, actions)):
            self.sims[i].set_state(np.concatenate([[0.0], o[:8]]), o[8:])
            nxt[i] = self.sims[i].step(a)[0]
        return nxt, np.zeros(len(obs), bool)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dataset", default="random")
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--rollout", type=int, default=5)
    parser.add_argument("--lambda-T", type=float, default=0.5)
    parser.add_argument("--fit-steps", type=int, default=4000)
    parser.add_argument("--real-ratio", type=float, default=0.0)
    parser.add_argument("--true-dynamics", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = registry.environment("halfcheetah")
    data = load_offline(env, args.dataset, args.seed)
    learner = pbrl_bench.learners()["sb3-sac"](steps=args.steps, rollout_length=args.rollout,
                                               real_ratio=args.real_ratio)
    start = time.perf_counter()
    if args.true_dynamics:
        from stable_baselines3 import SAC

        dynamics = TrueDynamics(data.observations[:, :-1][data.mask], env.action_space, learner.n_envs)
        objective = Objective(fn=lambda obs, actions, nxt, t: env.reward(obs, actions, nxt))
        vec_env = BoxModelVecEnv(dynamics, objective, learner.n_envs, args.rollout, args.seed)  # type: ignore[arg-type]
        agent = SAC("MlpPolicy", vec_env, seed=args.seed, device="cpu", verbose=0, **learner.sac_kwargs)
        agent.learn(args.steps)
        policy, in_model = SACPolicy(agent), float("nan")
        label = "true dynamics"
    else:
        family = pbrl_bench.model_families()["gaussian"](steps=args.fit_steps)
        model = family.fit(data, model_spec(env), seed=args.seed, cache_dir=data_dir() / "models")
        true_reward = pbrl_bench.TrueReward(step=lambda obs, actions, nxt, t: env.reward(obs, actions, nxt))
        objective = model.objective(base=true_reward, transition_coef=-args.lambda_T)
        policy = learner.optimize(model, objective, seed=args.seed)
        rollouts = model.simulate(policy, EPISODES, np.random.default_rng(0), horizon=env.horizon)
        obs = rollouts.observations
        in_model = float(env.reward(obs[:, :-1], rollouts.actions, obs[:, 1:]).sum(axis=1).mean())
        label = f"T_hat (fit {args.fit_steps} steps), lambda_T {args.lambda_T}, real {args.real_ratio}"
    seconds = time.perf_counter() - start
    result = evaluate(env, policy, np.random.default_rng(0), episodes=EPISODES)
    references = env.reference_returns()
    assert references is not None
    score = references.score(result.value)
    print(f"| {args.dataset} | seed {args.seed} | {label} | k {args.rollout} | {args.steps} "
          f"| {result.value:.1f} ± {result.stderr:.1f} | {score:.1f} | {in_model:.1f} | {seconds:.0f} |")


if __name__ == "__main__":
    main()
