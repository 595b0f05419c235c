"""The environment contract."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np

from pbrl_bench.tabular import TabularMDP


class Environment(ABC):
    """An environment plugin: ground truth plus what models may see.

    Ground truth (``make``, ``reward``, ``tabular_mdp``, ``generate_episodes``)
    reaches only the oracle, the evaluator, the dataset builder and online
    strategies. Models see ``features`` and the reward-free offline data.

    Class attributes:
        name: registry name.
        horizon: decisions per episode ``H``.
        r_max: bound on a step's |reward|; scales the transition uncertainty ``u_T``.
        feature_dim: length ``F`` of :meth:`features`.
        feature_of: ``"state-action"`` (features depend on obs and action) or
            ``"next-state"`` (features depend on the next observation only).
        dataset_variants: names accepted by :meth:`generate_episodes`.
        defaults: trial settings this environment prefers (``batch_size``,
            ``lambda_T``, ``lambda_R``, ``transition_model``, ``reward_model``, ...).
    """

    name: ClassVar[str]
    horizon: ClassVar[int]
    r_max: ClassVar[float]
    feature_dim: ClassVar[int]
    feature_of: ClassVar[Literal["state-action", "next-state"]] = "state-action"
    dataset_variants: ClassVar[tuple[str, ...]] = ("paper",)
    defaults: ClassVar[dict[str, Any]] = {}

    @property
    @abstractmethod
    def observation_space(self) -> gym.Space: ...

    @property
    @abstractmethod
    def action_space(self) -> gym.Space: ...

    @abstractmethod
    def make(self) -> gym.Env:
        """A fresh true environment (registered with gymnasium, so it has a spec)."""

    @abstractmethod
    def generate_episodes(self, variant: str, seed: int) -> list[Any]:
        """Episodes of the behaviour policy of ``variant`` as Minari ``EpisodeBuffer`` s.

        Deterministic given ``seed``; rewards are the true ones (stripped on load).
        """

    @abstractmethod
    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(..., *obs_shape), (..., *act_shape), (..., *obs_shape) -> (..., F) float32."""

    @abstractmethod
    def reward(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """True reward of each step, shape (...)."""

    def tabular_mdp(self) -> TabularMDP | None:
        """The exact MDP with the true reward, or ``None`` when states are not enumerable."""
        return None

    def describe(self, obs: Any) -> str:
        """A human-readable rendering of one observation (query logs, human labellers)."""
        return str(np.asarray(obs).tolist())
