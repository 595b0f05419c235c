"""``sb3-sac``: stable-baselines3 SAC trained in short rollouts of a Box learned model (MOPO-style).

Each ``optimize`` trains SAC in a :class:`BoxModelVecEnv`: ``n_envs`` rollouts of
``rollout_length`` steps branched from the data's observations, paying the objective (the
penalised learned reward). One transition per rollout row per step, one gradient step per
transition (``gradient_steps=-1``). A warm start continues the previous policy's agent (networks,
optimisers, entropy coefficient) for ``warm_steps`` transitions with an emptied replay buffer, since
its transitions were paid by the previous round's objective.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pbrl_bench import BoxModel, LearnedModel, Objective, Policy, PolicyLearner
from pbrl_bench_plugins.learners import sb3_arrays
from pbrl_bench_plugins.learners.box_vec_env import BoxModelVecEnv, SACPolicy
from pbrl_bench_plugins.learners.mixed_replay import MixedReplayBuffer


class SB3SAC(PolicyLearner):
    """SAC (stable-baselines3, CPU, one torch thread) in a Box learned model.

    steps: transitions (= gradient steps) of a fresh training run.
    warm_steps: transitions when continuing from a ``warm_start`` policy (SB3's ``learning_starts``,
        100 transitions, are collected again first, since the buffer is emptied).
    rollout_length: MOPO's horizon ``k`` of the branched rollouts.
    n_envs: rollouts stepped side by side.
    real_ratio: share of each SAC batch drawn from the data's own transitions, paid by the same
        objective (MOPO uses 0.05); 0 trains on model rollouts alone.
    real_transitions: data transitions drawn (and paid) per ``optimize`` for that share.
    sac_kwargs: passed to ``stable_baselines3.SAC``; defaults: a 50,000-transition buffer (a few
        rounds of rollouts), ``gradient_steps=-1`` and SB3's own (``gamma=0.99``, batch 256, [256, 256]).
    """

    supported_models = (BoxModel,)
    policy_modules = ("stable_baselines3", "torch", "gymnasium")  # what a SAC agent pickles

    def __init__(self, steps: int = 10_000, warm_steps: int = 1_000, rollout_length: int = 5, n_envs: int = 100,
                 real_ratio: float = 0.0, real_transitions: int = 50_000, **sac_kwargs: Any):
        if not 0 <= real_ratio < 1:
            raise ValueError(f"real_ratio must be in [0, 1), got {real_ratio!r}")
        self.steps, self.warm_steps, self.rollout_length, self.n_envs = steps, warm_steps, rollout_length, n_envs
        self.real_ratio, self.real_transitions = real_ratio, real_transitions
        self.sac_kwargs = {"buffer_size": 50_000, "gradient_steps": -1, **sac_kwargs}
        if real_ratio > 0:
            self.sac_kwargs.update(replay_buffer_class=MixedReplayBuffer,
                                   replay_buffer_kwargs={"real_ratio": real_ratio})

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        from stable_baselines3 import SAC

        torch.set_num_threads(1)
        self.check_model(model, "sb3-sac")
        assert isinstance(model, BoxModel) and objective.fn is not None
        env = BoxModelVecEnv(model, objective, self.n_envs, self.rollout_length, seed)
        if isinstance(warm_start, SACPolicy) and warm_start.agent.observation_space == env.observation_space:
            agent = warm_start.agent
            agent.set_env(env)
            agent.replay_buffer.reset()
            agent.set_random_seed(seed)
            self._pay_real(agent, model, objective, seed)
            agent.learn(self.warm_steps, reset_num_timesteps=True)
            return SACPolicy(agent)
        agent = SAC("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **self.sac_kwargs)
        self._pay_real(agent, model, objective, seed)
        agent.learn(self.steps)
        return SACPolicy(agent)

    def policy_arrays(self, policy: Policy) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
        """Sealed mode: a ``SACPolicy`` as its actor's parameters (what ``predict`` uses)."""
        if not isinstance(policy, SACPolicy):
            return None
        network = getattr(policy.agent, "policy", policy.agent)
        shape = list(network.observation_space.shape)
        return {"kind": "sb3-sac", "observation_shape": shape}, sb3_arrays.network_arrays(network.actor)

    def policy_from_arrays(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
                           model: LearnedModel) -> Policy:
        """A ``SACPolicy`` on a fresh SB3 SAC network of this learner's settings, its actor loaded."""
        from stable_baselines3.sac.policies import SACPolicy as Network

        shape = header.get("observation_shape")
        if header.get("kind") != "sb3-sac" or not isinstance(model, BoxModel) or not isinstance(shape, list) \
                or not all(type(n) is int and 0 < n < 1 << 20 for n in shape) or len(shape) != 1:
            raise ValueError(f"not an sb3-sac policy of a Box model: {dict(header)}"[:200])
        torch.set_num_threads(1)
        space = gym.spaces.Box(-np.inf, np.inf, tuple(shape), np.float32)
        network = Network(space, model.action_space, sb3_arrays.constant,
                          **sb3_arrays.policy_kwargs(self.sac_kwargs))
        sb3_arrays.load_network(network.actor, arrays)
        return SACPolicy(network.to("cpu"))

    def _pay_real(self, agent: Any, model: BoxModel, objective: Objective, seed: int) -> None:
        """Give a mixed replay buffer this round's data transitions, paid by this round's objective."""
        if isinstance(agent.replay_buffer, MixedReplayBuffer):
            agent.replay_buffer.use(model, objective, self.real_transitions, np.random.default_rng(seed))
