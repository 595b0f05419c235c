"""A stable-baselines3 ``VecEnv`` that steps a factored learned model, all episodes at once."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench import FactoredModel, Objective, Policy
from pbrl_bench_plugins.learners.model_vec_env import ModelVecEnv


def encode(state: np.ndarray, t: np.ndarray, nvec: np.ndarray, horizon: int) -> np.ndarray:
    """states (N, F), decision indices (N,) -> (N, Σ nvec + 1) float32: one-hot factors, then t / H."""
    offsets = np.concatenate([[0], np.cumsum(nvec)[:-1]])
    out = np.zeros((len(state), int(nvec.sum()) + 1), np.float32)
    rows = np.arange(len(state))[:, None]
    out[rows, offsets + np.asarray(state, dtype=np.int64)] = 1.0
    out[:, -1] = np.asarray(t) / horizon
    return out


class FactoredModelVecEnv(ModelVecEnv):
    """``n_envs`` episodes of a factored learned ``model`` paying ``objective.fn``.

    Starts are drawn from the data's start states; steps sample ``T_hat``; an
    episode ends on a sampled end or after ``horizon`` decisions (reported as a
    termination: the finite-horizon value there is 0). Observations: ``encode``.
    """

    def __init__(self, model: FactoredModel, objective: Objective, n_envs: int, seed: int):
        self.model, self.objective = model, objective
        self.nvec, self.horizon = model.nvec, model.horizon
        space = gym.spaces.Box(0.0, 1.0, (int(self.nvec.sum()) + 1,), np.float32)
        self.render_mode = None
        super().__init__(n_envs, space, gym.spaces.Discrete(model.n_actions))
        self._rng = np.random.default_rng(seed)
        self._state = model.start_states(n_envs, self._rng)
        self._t = np.zeros(n_envs, np.int64)
        self._actions = np.zeros(n_envs, np.int64)

    def _obs(self) -> np.ndarray:
        return encode(self._state, self._t, self.nvec, self.horizon)

    def reset(self) -> np.ndarray:
        self._state = self.model.start_states(self.num_envs, self._rng)
        self._t[:] = 0
        return self._obs()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        nxt, ended = self.model.step(self._state, self._actions, self._rng)
        reward = self.objective.fn(self._state, self._actions, nxt, self._t).astype(np.float32)
        self._state, self._t = nxt, self._t + 1
        done = ended | (self._t >= self.horizon)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            final = self._obs()
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = final[i]
            self._state[done] = self.model.start_states(int(done.sum()), self._rng)
            self._t[done] = 0
        return self._obs(), reward, done, infos


@dataclass(frozen=True)
class SB3FactoredPolicy(Policy):
    """A PPO agent trained in a ``FactoredModelVecEnv``, acting greedily on ``encode``d states."""

    agent: Any = field(compare=False, repr=False)
    nvec: np.ndarray = field(compare=False, repr=False)
    horizon: int = 0

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        encoded = encode(obs, np.full(len(obs), t), self.nvec, self.horizon)
        actions, _ = self.agent.predict(encoded, deterministic=True)
        return np.asarray(actions, dtype=np.int64)
