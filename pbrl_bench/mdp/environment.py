"""A base class for environment plugins with an exact, enumerable MDP."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from minari.data_collector import EpisodeBuffer

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.tabular import TabularMDP

Behaviour = Callable[[list[int], int, np.random.Generator], int]
"""(observations so far, decision index t, rng) -> action: may depend on the history."""

U_T_UNSEEN = ("max", "disagreement")
"""The reading ``u_T_unseen``: ``u_T`` at an action the data never took in a state it acted in,
``2·r_max`` (``max``) or the members' disagreement (``disagreement``, the paper's formula read
literally); the tabular model families take it as ``ModelSpec.options["unseen"]``."""


class MDPEnvironment(Environment):
    """An :class:`Environment` defined by a :class:`TabularMDP`.

    Subclasses set ``gym_id`` (registered with gymnasium by their module) and
    implement :meth:`build_mdp` and :meth:`behaviour`; their ``readings`` extend
    :attr:`readings` (``u_T_unseen``, :data:`U_T_UNSEEN`). Observations are state
    indices; ``features`` is the one-hot of the state (``feature_dim`` = S),
    and the true reward is read from the MDP's reward.
    """

    gym_id: str
    readings: ClassVar[dict[str, tuple[str, ...]]] = {"u_T_unseen": U_T_UNSEEN}

    def model_options(self) -> dict[str, Any]:
        return {**super().model_options(), "unseen": self.reading("u_T_unseen")}

    def build_mdp(self) -> TabularMDP:
        raise NotImplementedError

    def behaviour(self, variant: str) -> tuple[Behaviour, int]:
        """(behaviour policy, number of episodes) of dataset ``variant``."""
        raise NotImplementedError

    @functools.cached_property
    def _mdp(self) -> TabularMDP:
        return self.build_mdp()

    def tabular_mdp(self) -> TabularMDP:
        return self._mdp

    def _readings_changed(self) -> None:
        self.__dict__.pop("_mdp", None)  # rebuilt under the new readings

    @property
    def observation_space(self) -> gym.Space:
        return gym.spaces.Discrete(self._mdp.n_states)

    @property
    def action_space(self) -> gym.Space:
        return gym.spaces.Discrete(self._mdp.n_actions)

    def make(self) -> gym.Env:
        return gym.make(self.gym_id)

    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return np.eye(self._mdp.n_states, dtype=np.float32)[np.asarray(obs, dtype=int)]

    def reward(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray,
               t: np.ndarray | None = None) -> np.ndarray:
        s, a = np.asarray(obs, dtype=int), np.asarray(actions, dtype=int)
        R = self._mdp.R
        return R[s, a] if R.ndim == 2 else R[s, a, np.asarray(next_obs, dtype=int)]

    def generate_episodes(self, variant: str, seed: int) -> list[Any]:
        behaviour, n_episodes = self.behaviour(variant)
        return collect_episodes(self.make(), behaviour, n_episodes, seed, self.horizon)


def collect_episodes(
    env: gym.Env, behaviour: Behaviour, n_episodes: int, seed: int, horizon: int
) -> list[EpisodeBuffer]:
    """Run ``behaviour`` for ``n_episodes`` in ``env``; reset seeds are ``seed``, ``seed+1``, ...

    Returns Minari episode buffers with the true rewards.
    """
    rng = np.random.default_rng(seed)
    episodes = []
    for i in range(n_episodes):
        obs, _ = env.reset(seed=seed * 100_003 + i)
        observations, actions, rewards, terms, truncs = [int(obs)], [], [], [], []
        for t in range(horizon):
            action = int(behaviour(observations, t, rng))
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(int(obs))
            actions.append(action)
            rewards.append(float(reward))
            terms.append(bool(terminated))
            truncs.append(bool(truncated or (t == horizon - 1 and not terminated)))
            if terminated or truncated:
                break
        episodes.append(
            EpisodeBuffer(
                id=i, observations=observations, actions=actions, rewards=rewards,
                terminations=terms, truncations=truncs, infos={},
            )
        )
    env.close()
    return episodes


def register_gym(gym_id: str, entry_point: str) -> None:
    """Register ``gym_id`` with gymnasium once (idempotent)."""
    if gym_id not in gym.registry:
        gym.register(id=gym_id, entry_point=entry_point, disable_env_checker=True)
