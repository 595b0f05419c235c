"""A stable-baselines3 ``VecEnv`` of short rollouts branched from the data in a Box learned model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench import BoxModel, Objective, Policy
from pbrl_bench_plugins.learners.model_vec_env import ModelVecEnv


class BoxModelVecEnv(ModelVecEnv):
    """``n_envs`` rollouts of at most ``rollout_length`` steps (MOPO's ``k``) in ``model``, paying
    ``objective.fn``.

    Each rollout starts at an observation drawn from the data (``branch_states``) and is
    truncated after ``rollout_length`` steps (reported as ``TimeLimit.truncated``, so SAC
    bootstraps there); a step the model says ended is a termination. Observations are the
    float32 observation; the decision index handed to ``objective.fn`` is the step within the
    branch (the true HalfCheetah reward and the learned rewards do not depend on it).
    """

    def __init__(self, model: BoxModel, objective: Objective, n_envs: int, rollout_length: int, seed: int):
        self.model, self.objective, self.rollout_length = model, objective, rollout_length
        self._rng = np.random.default_rng(seed)
        self._state = model.branch_states(n_envs, self._rng)
        space = gym.spaces.Box(-np.inf, np.inf, self._state.shape[1:], np.float32)
        self.render_mode = None
        super().__init__(n_envs, space, model.action_space)
        self._t = np.zeros(n_envs, np.int64)
        self._actions = np.zeros((n_envs, *model.action_space.shape), np.float32)

    def reset(self) -> np.ndarray:
        self._state = self.model.branch_states(self.num_envs, self._rng)
        self._t[:] = 0
        return self._state.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        space = self.model.action_space
        actions = np.asarray(actions, np.float32).reshape(self._actions.shape)
        self._actions = np.clip(actions, space.low, space.high)

    def step_wait(self):
        nxt, ended = self.model.step(self._state, self._actions, self._rng)
        reward = np.asarray(self.objective.fn(self._state, self._actions, nxt, self._t), np.float32)
        self._state, self._t = nxt, self._t + 1
        truncated = ~ended & (self._t >= self.rollout_length)
        done = ended | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            infos[i] = {"terminal_observation": nxt[i].astype(np.float32),
                        "TimeLimit.truncated": bool(truncated[i])}
        if done.any():
            self._state = self._state.copy()
            self._state[done] = self.model.branch_states(int(done.sum()), self._rng)
            self._t[done] = 0
        return self._state.astype(np.float32), reward, done, infos


@dataclass(frozen=True)
class SACPolicy(Policy):
    """The deterministic (mean) action of ``agent``, an SB3 ``SAC`` (or, in a pickled copy, its
    policy network, which predicts alike), on float32 observations."""

    agent: Any = field(compare=False, repr=False)

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        actions, _ = self.agent.predict(np.asarray(obs, np.float32), deterministic=True)
        return np.asarray(actions, np.float32)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as the agent's policy network alone (a sealed worker sends its policies to the
        trusted process): the agent's environment holds the objective's closures and its replay
        buffer tens of thousands of transitions."""
        return (SACPolicy, (getattr(self.agent, "policy", self.agent),))
