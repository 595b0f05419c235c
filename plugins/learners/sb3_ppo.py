"""``sb3-ppo``: stable-baselines3 PPO trained inside the learned model.

Factored models (MiniGrid) are stepped by :class:`FactoredModelVecEnv`, all
episodes in one batch, and give a :class:`SB3FactoredPolicy`.

For tabular models the training env (:class:`LearnedTabularEnv`) samples ``s_0 ~ init_``, pays
``objective.table[s, a]``, samples ``s' ~ T_hat(· | s, a)`` and ends on a
state of ``terminal_`` or after ``horizon`` decisions. Observations are the
one-hot state followed by the normalised decision index ``t / H``, so the
finite-horizon problem is Markov. Reaching the horizon is reported as a
termination (the finite-horizon value there is 0), never as a truncation,
so PPO does not bootstrap past ``H``.

The returned :class:`PPOPolicy` is a :class:`~pbrl_bench.TabularPolicy` whose
probs (H, S, A) are read off the trained network for every (t, s) (greedy by
default, as SB3's ``predict(deterministic=True)``), so the harness evaluates
it exactly; it keeps the SB3 model so a later ``optimize`` can continue
training it (``warm_start``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pbrl_bench import Objective, PbrlBenchError, Policy, PolicyLearner, TabularPolicy
from pbrl_bench_plugins.learners.factored_vec_env import FactoredModelVecEnv, SB3FactoredPolicy


class LearnedTabularEnv(gym.Env):
    """A gymnasium env stepping a learned tabular model.

    P: (S, A, S) transition probabilities; init: (S,); terminal: (S,) bool;
    reward: (S, A) step reward; horizon: decisions per episode.
    Observation: (S + 1,) float32, one-hot state then ``t / horizon``.
    """

    metadata = {"render_modes": []}

    def __init__(self, P: np.ndarray, init: np.ndarray, terminal: np.ndarray, reward: np.ndarray,
                 horizon: int):
        S, A = reward.shape
        self._cdf = np.cumsum(np.asarray(P, dtype=np.float64), axis=-1)  # (S, A, S)
        self._init_cdf = np.cumsum(np.asarray(init, dtype=np.float64))
        self._terminal, self._reward, self.horizon = np.asarray(terminal, bool), reward, horizon
        self.n_states = S
        self.observation_space = gym.spaces.Box(0.0, 1.0, (S + 1,), np.float32)
        self.action_space = gym.spaces.Discrete(A)
        self._state, self._t = 0, 0

    def _draw(self, cdf: np.ndarray) -> int:
        """Inverse-CDF draw (rows of float32 models may not sum to exactly 1)."""
        return min(int(np.searchsorted(cdf, self.np_random.random() * cdf[-1], side="right")),
                   self.n_states - 1)

    def observation(self, state: int, t: int) -> np.ndarray:
        obs = np.zeros(self.n_states + 1, np.float32)
        obs[state] = 1.0
        obs[-1] = t / self.horizon
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._state, self._t = self._draw(self._init_cdf), 0
        return self.observation(self._state, 0), {}

    def step(self, action):
        s, a = self._state, int(action)
        reward = float(self._reward[s, a])
        self._state, self._t = self._draw(self._cdf[s, a]), self._t + 1
        terminated = bool(self._terminal[self._state]) or self._t >= self.horizon
        return self.observation(self._state, self._t), reward, terminated, False, {}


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

    name = "sb3-ppo"

    def __init__(self, total_timesteps: int = 20_000, warm_timesteps: int | None = None,
                 deterministic: bool = True, n_envs: int = 16, **ppo_kwargs: Any):
        self.total_timesteps, self.n_envs = total_timesteps, n_envs
        self.warm_timesteps = total_timesteps if warm_timesteps is None else warm_timesteps
        self.deterministic = deterministic
        self.ppo_kwargs = {"gamma": 1.0, "n_steps": 512, **ppo_kwargs}

    def optimize(self, model, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        torch.set_num_threads(1)
        if hasattr(model, "start_states") and objective.fn is not None:
            return self._optimize_factored(model, objective, warm_start, seed)
        if not hasattr(model, "ensemble") or objective.table is None:
            raise PbrlBenchError("sb3-ppo needs a learned model (tabular or factored) and its objective")
        env = LearnedTabularEnv(model.P, model.ensemble.init_, model.ensemble.terminal_,
                                np.asarray(objective.table, dtype=np.float64), model.horizon)
        previous = warm_start.agent if isinstance(warm_start, PPOPolicy) else None
        agent = self._train(env, previous, self.ppo_kwargs, seed)
        return PPOPolicy(self.read_off(agent, env), agent)

    def _optimize_factored(self, model, objective: Objective, warm_start: Policy | None, seed: int) -> Policy:
        """PPO in ``n_envs`` batched episodes of a factored learned model."""
        env = FactoredModelVecEnv(model, objective, self.n_envs, seed)
        previous = warm_start.agent if isinstance(warm_start, SB3FactoredPolicy) else None
        kwargs = {**self.ppo_kwargs, "n_steps": max(1, self.ppo_kwargs["n_steps"] // self.n_envs)}
        agent = self._train(env, previous, kwargs, seed)
        return SB3FactoredPolicy(agent, model.ensemble.nvec, model.horizon)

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

    def read_off(self, agent, env: LearnedTabularEnv) -> np.ndarray:
        """(H, S, A) action probabilities of ``agent`` at every decision and state."""
        S, A = env.n_states, int(env.action_space.n)
        probs = np.zeros((env.horizon, S, A))
        eye = np.eye(S, dtype=np.float32)
        with torch.no_grad():
            for t in range(env.horizon):
                obs = np.concatenate([eye, np.full((S, 1), t / env.horizon, np.float32)], axis=1)
                dist = agent.policy.get_distribution(torch.as_tensor(obs)).distribution
                p = dist.probs.numpy().astype(np.float64)
                probs[t] = np.eye(A)[p.argmax(axis=1)] if self.deterministic else p / p.sum(1, keepdims=True)
        return probs
