"""Reward features a sealed worker may hold: callables that carry no ground truth.

An environment hands strategies its features through :meth:`Environment.featurizer
<pbrl_bench.Environment.featurizer>`: a picklable callable whose class lives outside
the environment's module (a sealed worker cannot import that module). For Discrete
spaces the default is a :class:`FeatureTable` of the environment's ``features``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np


class FeatureTable:
    """Features of an enumerable space, looked up in a table.

    table: (S, A, F) features of each (state, action) for ``"state-action"`` features,
        (S, F) features of each next state for ``"next-state"`` ones.
    """

    def __init__(self, table: np.ndarray, feature_of: Literal["state-action", "next-state"]):
        self.table, self.feature_of = table, feature_of

    def __call__(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(...) state indices, (...) actions, (...) next state indices -> (..., F)."""
        if self.feature_of == "next-state":
            return np.asarray(self.table[np.asarray(next_obs, dtype=int)])
        return np.asarray(self.table[np.asarray(obs, dtype=int), np.asarray(actions, dtype=int)])


class StepConcatenation:
    """``(obs, action, next obs)`` concatenated: (..., 2·obs_dim + act_dim) float32."""

    def __call__(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(obs, np.float32), np.asarray(actions, np.float32),
                               np.asarray(next_obs, np.float32)], axis=-1)
