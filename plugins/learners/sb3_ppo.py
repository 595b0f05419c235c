"""``sb3-ppo``: stable-baselines3 PPO trained inside the learned model.

Factored models (MiniGrid) are stepped by :class:`FactoredModelVecEnv`, all
episodes in one batch, and give a :class:`SB3FactoredPolicy`.

For enumerable models the training env is the learned MDP paying
``objective.table`` as a :class:`~pbrl_bench.MDPGymEnv` with ``markov=True``:
observations are the one-hot state and ``t / H``, and the horizon is a
termination, so PPO does not bootstrap past ``H``.

The returned :class:`PPOPolicy` is a :class:`~pbrl_bench.TabularPolicy` whose
probs (H, S, A) are read off the trained network for every (t, s) (greedy by
default, as SB3's ``predict(deterministic=True)``), so the harness evaluates
it exactly; it keeps the SB3 model so a later ``optimize`` can continue
training it (``warm_start``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from pbrl_bench import (
    EnumerableModel,
    FactoredModel,
    LearnedModel,
    MDPGymEnv,
    Objective,
    Policy,
    PolicyLearner,
    TabularMDP,
    TabularPolicy,
)
from pbrl_bench_plugins.learners import sb3_arrays
from pbrl_bench_plugins.learners.factored_vec_env import FactoredModelVecEnv, SB3FactoredPolicy


@dataclass(frozen=True)
class PPOPolicy(TabularPolicy):
    """probs (H, S, A) read off ``agent``, the SB3 ``PPO`` it came from (for warm starts)."""

    agent: Any = field(default=None, compare=False, repr=False)


class SB3PPO(PolicyLearner):
    """PPO (stable-baselines3, CPU, one torch thread) in the learned tabular model.

    total_timesteps: environment steps of a fresh training run.
    warm_timesteps: steps when continuing from a ``warm_start`` policy (default: total_timesteps).
    deterministic: read off the greedy action (True) or the network's action probabilities.
    n_envs: batched episodes per step in a factored model (``n_steps`` is then split across them).
    ppo_kwargs: passed to ``stable_baselines3.PPO``. Defaults: ``gamma=1`` (the undiscounted
        finite-horizon return the harness evaluates) and ``n_steps=512`` (more updates per
        run than SB3's 2048: 98 vs 62 on Gridworld's true model at 20k timesteps).
    """


    def __init__(self, total_timesteps: int = 20_000, warm_timesteps: int | None = None,
                 deterministic: bool = True, n_envs: int = 16, **ppo_kwargs: Any):
        self.total_timesteps, self.n_envs = total_timesteps, n_envs
        self.warm_timesteps = total_timesteps if warm_timesteps is None else warm_timesteps
        self.deterministic = deterministic
        self.ppo_kwargs = {"gamma": 1.0, "n_steps": 512, **ppo_kwargs}

    supported_models = (EnumerableModel, FactoredModel)
    policy_modules = ("stable_baselines3", "torch", "gymnasium")  # what a PPO agent pickles

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        torch.set_num_threads(1)
        self.check_model(model)
        if isinstance(model, FactoredModel):
            return self._optimize_factored(model, objective, warm_start, seed)
        assert isinstance(model, EnumerableModel) and objective.table is not None
        mdp = TabularMDP(model.P, np.asarray(objective.table, dtype=np.float64), model.init, model.horizon,
                         model.terminal)
        env = MDPGymEnv(mdp, markov=True)
        previous = warm_start.agent if isinstance(warm_start, PPOPolicy) else None
        agent = self._train(env, previous, self.ppo_kwargs, seed)
        return PPOPolicy(self.read_off(agent, env), agent)

    def policy_arrays(self, policy: Policy) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
        """Sealed mode: an ``SB3FactoredPolicy`` as its network's parameters (a ``PPOPolicy``
        crosses as its table)."""
        if not isinstance(policy, SB3FactoredPolicy):
            return None
        return {"kind": "sb3-ppo-factored"}, sb3_arrays.network_arrays(policy.agent.policy)

    def policy_from_arrays(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
                           model: LearnedModel) -> Policy:
        """An ``SB3FactoredPolicy`` on a fresh PPO network of this learner's settings for ``model``."""
        from types import SimpleNamespace

        import gymnasium as gym
        from stable_baselines3.common.policies import ActorCriticPolicy

        if header.get("kind") != "sb3-ppo-factored" or not isinstance(model, FactoredModel):
            raise ValueError(f"not an sb3-ppo-factored policy of a factored model: {dict(header)}"[:200])
        torch.set_num_threads(1)
        space = gym.spaces.Box(0.0, 1.0, (int(model.nvec.sum()) + 1,), np.float32)
        network = ActorCriticPolicy(space, gym.spaces.Discrete(model.n_actions), sb3_arrays.constant,
                                    **sb3_arrays.policy_kwargs(self.ppo_kwargs))
        sb3_arrays.load_network(network, arrays)
        return SB3FactoredPolicy(SimpleNamespace(policy=network, predict=network.predict), model.nvec,
                                 model.horizon)

    def _optimize_factored(self, model: FactoredModel, objective: Objective, warm_start: Policy | None,
                           seed: int) -> Policy:
        """PPO in ``n_envs`` batched episodes of a factored learned model."""
        env = FactoredModelVecEnv(model, objective, self.n_envs, seed)
        previous = warm_start.agent if isinstance(warm_start, SB3FactoredPolicy) else None
        kwargs = {**self.ppo_kwargs, "n_steps": max(1, self.ppo_kwargs["n_steps"] // self.n_envs)}
        agent = self._train(env, previous, kwargs, seed)
        return SB3FactoredPolicy(agent, model.nvec, model.horizon)

    def _train(self, env, previous, ppo_kwargs: dict[str, Any], seed: int):
        """Continue ``previous`` (an SB3 PPO) in ``env`` when its spaces fit, else train a fresh one."""
        from stable_baselines3 import PPO

        if previous is not None and previous.observation_space == env.observation_space:
            previous.set_env(env)
            previous.set_random_seed(seed)
            previous.learn(self.warm_timesteps, reset_num_timesteps=False)
            return previous
        agent = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ppo_kwargs)
        agent.learn(self.total_timesteps)
        return agent

    def read_off(self, agent, env: MDPGymEnv) -> np.ndarray:
        """(H, S, A) action probabilities of ``agent`` at every decision and state."""
        S, A, horizon = env.mdp.n_states, env.mdp.n_actions, env.mdp.horizon
        probs = np.zeros((horizon, S, A))
        eye = np.eye(S, dtype=np.float32)
        with torch.no_grad():
            for t in range(horizon):
                obs = np.concatenate([eye, np.full((S, 1), t / horizon, np.float32)], axis=1)
                dist = agent.policy.get_distribution(torch.as_tensor(obs)).distribution
                p = dist.probs.numpy().astype(np.float64)
                probs[t] = np.eye(A)[p.argmax(axis=1)] if self.deterministic else p / p.sum(1, keepdims=True)
        return probs
