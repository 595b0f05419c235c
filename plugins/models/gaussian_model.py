"""The learned model of an environment with continuous (Box) observations and actions."""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np

from pbrl_bench import (
    BoxModel,
    Featurizer,
    Objective,
    ObjectiveRecipe,
    ObjectiveTerms,
    Policy,
    Trajectories,
    rollout,
    step_objective,
)
from pbrl_bench_plugins.models.gaussian import GaussianTransitionEnsemble

MARGIN = 0.1
"""Sampled observations are clipped to the data's range widened by this fraction of it on each side."""
REMEMBERED_ROWS = 10_000
"""``u_T`` of a batch of at least this many rows is remembered by its content (at most
``REMEMBERED_BATCHES`` of them): a model-free learner (``td3-bc``) pays every step of the data again
in each round, and ``u_T`` of 1M steps costs about a minute of CPU."""
REMEMBERED_BATCHES = 64


class GaussianEnsembleModel(ObjectiveRecipe, BoxModel):
    """``T_hat`` (the members' uniform mixture), ``u_T`` and the objectives of a Gaussian ensemble.

    Episodes never end before the horizon (HalfCheetah never terminates). Rollouts start from
    the data's start observations (``start_states``); learners branch short rollouts from any
    observation of the data (``branch_states``, MOPO). A sampled next observation is clipped to
    the data's range widened by ``MARGIN`` per dimension, so 1000-step rollouts stay finite.
    """

    def __init__(self, ensemble: GaussianTransitionEnsemble, data: Trajectories, horizon: int, r_max: float,
                 featurize: Featurizer, action_space: gym.spaces.Box):
        self.ensemble, self.horizon, self.r_max = ensemble, horizon, r_max
        self.featurize, self.action_space = featurize, action_space
        self.states = data.observations[:, :-1][data.mask]
        self._data, self._steps = data, np.argwhere(data.mask)  # (episode, t) of every step
        self.starts = data.observations[:, 0]
        low, high = self.states.min(axis=0), self.states.max(axis=0)
        self.low, self.high = low - MARGIN * (high - low), high + MARGIN * (high - low)
        self._remembered: dict[bytes, np.ndarray] = {}

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """(N,) ``r_max`` × the members' max pairwise mean distance at (obs (N, D), actions (N, A));
        remembered for large batches (``REMEMBERED_ROWS``)."""
        if len(obs) < REMEMBERED_ROWS:
            return self.r_max * self.ensemble.disagreement(obs, actions)
        obs, actions = np.ascontiguousarray(obs), np.ascontiguousarray(actions)
        digest = hashlib.blake2b(digest_size=16)
        for part in (obs, actions):
            digest.update(f"{part.dtype}{part.shape}".encode())
            digest.update(part.data)
        key = digest.digest()
        if key not in self._remembered:
            if len(self._remembered) >= REMEMBERED_BATCHES:
                self._remembered.clear()
            self._remembered[key] = self.r_max * self.ensemble.disagreement(obs, actions)
        return self._remembered[key].copy()

    def objective_of(self, terms: ObjectiveTerms) -> Objective:
        """``fn(obs, actions, next_obs, t)`` paying ``terms`` step by step (the learned rewards on
        ``featurize(obs, action, next obs)``)."""
        return step_objective(terms, self.featurize, self.u_T)

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, D) draws from the data's start observations."""
        return self.starts[rng.integers(len(self.starts), size=n)]

    def branch_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, D) draws from every observation the data acted in."""
        return self.states[rng.integers(len(self.states), size=n)]

    def data_transitions(self, n: int | None, rng: np.random.Generator
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(obs (n, D), actions (n, A), next obs (n, D)): draws of the data's own steps; ``n`` None:
        every step once, episode by episode."""
        steps = self._steps if n is None else self._steps[rng.integers(len(self._steps), size=n)]
        episode, t = steps.T
        obs, actions = self._data.observations, self._data.actions
        return obs[episode, t], actions[episode, t], obs[episode, t + 1]

    def data_episodes(self) -> np.ndarray:
        """(N,) int64: the episode of each step of ``data_transitions(None, ·)``."""
        return self._steps[:, 0].astype(np.int64)

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
        """A draw of next obs (N, D) from ``T_hat`` (clipped, class docstring); ends (N,) all False."""
        nxt = np.clip(self.ensemble.sample(obs, actions, rng), self.low, self.high)
        return nxt.astype(np.asarray(obs).dtype), np.zeros(len(obs), bool)

    def simulate(self, policy: Policy, n: int, rng: np.random.Generator,
                 horizon: int | None = None) -> Trajectories:
        """``n`` rollouts of ``policy`` in ``T_hat`` from the data's start observations, of ``horizon``
        decisions (default the model's; source ``"simulated"``)."""
        return rollout(self.start_states, lambda o, a, alive, rng: self.step(o, a, rng), policy, n,
                       horizon or self.horizon, rng, "simulated")
