"""Policies: what a learner returns and what rollouts and evaluation run."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np


def inverse_cdf(probs: np.ndarray, u: np.ndarray | float) -> np.ndarray:
    """Index of the category of each uniform draw ``u`` under ``probs``.

    probs: (..., K) rows of probabilities (float32 rows that sum to 1 only up to
    rounding are fine: a draw past the last cumulative sum takes the last index);
    u: (...) uniforms in [0, 1). Returns (...) int64: the number of cumulative
    sums below ``u``, clipped to ``K - 1``.
    """
    probs = np.asarray(probs)
    u = np.asarray(u)
    below = np.cumsum(probs, axis=-1) < u[..., None]
    index: np.ndarray = np.minimum(below.sum(axis=-1), probs.shape[-1] - 1).astype(np.int64)
    return index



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
            return np.asarray(p.argmax(axis=-1))
        return inverse_cdf(p, rng.random(len(p)))

    @staticmethod
    def uniform(horizon: int, n_states: int, n_actions: int) -> TabularPolicy:
        return TabularPolicy(np.full((horizon, n_states, n_actions), 1.0 / n_actions))


@dataclass(frozen=True)
class IndexedPolicy(Policy):
    """A deterministic policy over enumerated states: actions (H, S') per decision and row,
    where ``index(obs)`` (N, *obs_shape) -> (N,) gives each observation's row (a factored
    model's ``state_index``)."""

    actions: np.ndarray
    index: Callable[[np.ndarray], np.ndarray]

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        rows = self.index(obs)
        return np.asarray(self.actions[min(t, len(self.actions) - 1), rows], dtype=np.int64)


class UniformRandomPolicy(Policy):
    """Uniform over a gymnasium action space (the 0 of the score)."""

    def __init__(self, action_space: gym.Space[Any]):
        self.action_space = action_space

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        n = len(obs)
        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            return rng.integers(int(space.n), size=n)
        assert isinstance(space, gym.spaces.Box), f"no uniform policy for {space}"
        return rng.uniform(space.low, space.high, size=(n, *space.shape))
