"""Policies: what a learner returns and what rollouts and evaluation run."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


class Policy(ABC):
    """A possibly time-dependent, possibly stochastic policy."""

    @abstractmethod
    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        """obs: (N, *obs_shape) at decision ``t`` -> actions (N, *act_shape)."""


@dataclass(frozen=True)
class TabularPolicy(Policy):
    """probs: (H, S, A) action probabilities per decision and state."""

    probs: np.ndarray

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        p = self.probs[min(t, len(self.probs) - 1), np.asarray(obs, dtype=int)]
        if np.all(p.max(axis=-1) == 1.0):
            return p.argmax(axis=-1)
        u = rng.random(len(p))[:, None]
        return np.minimum((p.cumsum(axis=-1) < u).sum(axis=-1), p.shape[-1] - 1)

    @staticmethod
    def uniform(horizon: int, n_states: int, n_actions: int) -> TabularPolicy:
        return TabularPolicy(np.full((horizon, n_states, n_actions), 1.0 / n_actions))


class UniformRandomPolicy(Policy):
    """Uniform over a gymnasium action space (the 0 of the score)."""

    def __init__(self, action_space):
        self.action_space = action_space

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        n = len(obs)
        if hasattr(self.action_space, "n"):
            return rng.integers(self.action_space.n, size=n)
        low, high = self.action_space.low, self.action_space.high
        return rng.uniform(low, high, size=(n, *self.action_space.shape))
