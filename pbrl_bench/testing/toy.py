"""Self-contained toy plugins the contract checks run against (never registered).

A check of a third-party strategy or learner must not depend on which
first-party plugins happen to be installed, so :mod:`pbrl_bench.testing`
brings its own: a count-based model family, a deterministic labeller and an
exact dynamic-programming learner for the 4-state chain of
:mod:`pbrl_bench.testing.chain.environment` (kept apart: a sealed worker holds
the learner, never the environment), and small models of the other capabilities
(:class:`FactoredChain`, :class:`BoxLine`) for the learner checks. The chain's
plugins are handed to :func:`pbrl_bench.run_trial` as plugin objects (``plugins=``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np

from pbrl_bench.api.labeller import Labeller
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import EnumerableModel, LearnedModel, ModelFamily, ModelSpec
from pbrl_bench.api.objective import Objective, ObjectiveTerms
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.mdp.rollout import rollout
from pbrl_bench.mdp.tabular import optimal_policy_of
from pbrl_bench.models.enumerable import EnumerableTableModel
from pbrl_bench.models.objective import ObjectiveRecipe

CHAIN_STATES, CHAIN_ACTIONS, CHAIN_HORIZON = 4, 2, 4
NAMES = {"environment": "testing-chain", "model": "testing-counts", "labeller": "testing-deterministic",
         "learner": "testing-dp"}
"""The names the toy plugins run under in a check's trial config."""


class CountsFamily(ModelFamily):
    """Maximum-likelihood transition counts (unvisited rows stay put); ``u_T`` is
    ``r_max / (1 + visits)``."""

    observation_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)
    action_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)

    def fit(self, data: Trajectories, spec: ModelSpec, seed: int, previous: LearnedModel | None = None,
            cache_dir: Path | None = None) -> EnumerableTableModel:
        S, A = int(spec.observation_space.n), int(spec.action_space.n)  # type: ignore[attr-defined]
        counts = np.zeros((S, A, S))
        mask = data.mask
        np.add.at(counts, (data.observations[:, :-1][mask], data.actions[mask], data.observations[:, 1:][mask]), 1)
        visits = counts.sum(axis=-1)
        P = np.where(visits[..., None] > 0, counts / np.maximum(visits, 1)[..., None], np.eye(S)[:, None, :])
        init = np.bincount(data.observations[:, 0].astype(int), minlength=S) / len(data)
        return EnumerableTableModel(P, init, np.zeros(S, bool), spec.r_max / (1.0 + visits), spec.horizon,
                                    spec.featurize, spec.feature_of)


class DeterministicLabeller(Labeller):
    """``1[R(τ1) > R(τ2)]``, ties to the second."""

    def label(self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return (returns[:, 0] > returns[:, 1]).astype(np.int64)


class ExactDP(PolicyLearner):
    """Backward induction in an enumerable model."""

    supported_models = (EnumerableModel,)

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        self.check_model(model)
        assert isinstance(model, EnumerableModel)
        return optimal_policy_of(model.as_mdp(objective))


class _StepModel(ObjectiveRecipe, ABC):
    """What the step-by-step toy models share: zero ``u_T``, objectives of the true reward and
    rollouts by :meth:`step` from :meth:`start_states`."""

    horizon: int

    @abstractmethod
    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray: ...

    @abstractmethod
    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]: ...

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.zeros(np.broadcast(np.asarray(obs)[..., 0], np.asarray(actions)[..., 0]).shape)

    def objective_of(self, terms: ObjectiveTerms) -> Objective:
        """``base``'s step reward (``u_T`` is 0 and the toys know no reward ensemble)."""
        if terms.base is None:
            raise ValueError(f"{type(self).__name__} pays only a true reward (base=)")
        return Objective(fn=terms.base.step, terms=terms)

    def simulate(self, policy: Policy, n: int, rng: np.random.Generator, horizon: int | None = None
                 ) -> Trajectories:
        return rollout(self.start_states, lambda o, a, alive, r: self.step(o, a, r), policy, n,
                       horizon or self.horizon, rng, "simulated")


class FactoredChain(_StepModel):
    """A :class:`~pbrl_bench.FactoredModel`: the chain's true dynamics (``chain_p``) over one factor
    of 4 values, observations (N, 1) int64; the mode of a move is its planning table's row."""

    nvec = np.array([CHAIN_STATES])
    n_actions = CHAIN_ACTIONS
    horizon = CHAIN_HORIZON

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros((n, 1), np.int64)

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
        P = chain_p()[np.asarray(obs)[:, 0], np.asarray(actions)]
        nxt = (rng.random((len(P), 1)) > P.cumsum(axis=1)).sum(axis=1)
        return np.minimum(nxt, CHAIN_STATES - 1)[:, None].astype(np.int64), np.zeros(len(P), bool)

    def state_index(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs)[:, 0].astype(np.int64)

    def planning_tables(self, objective: Objective
                        ) -> tuple[np.ndarray, np.ndarray, Callable[[int], np.ndarray]]:
        assert objective.fn is not None
        nxt = chain_p().argmax(axis=-1)
        s, a = np.meshgrid(np.arange(CHAIN_STATES), np.arange(CHAIN_ACTIONS), indexing="ij")
        fn = objective.fn

        def reward_at(t: int) -> np.ndarray:
            paid = fn(s.reshape(-1, 1), a.reshape(-1), nxt.reshape(-1, 1), np.full(s.size, t))
            return np.asarray(paid).reshape(s.shape)

        return nxt, np.zeros(nxt.shape, bool), reward_at


def chain_p() -> np.ndarray:
    """(4, 2, 4) transitions of the chain: action 1 moves right w.p. 0.8 (else stays), 0 moves left."""
    P = np.zeros((CHAIN_STATES, CHAIN_ACTIONS, CHAIN_STATES))
    for s in range(CHAIN_STATES):
        P[s, 1, min(s + 1, CHAIN_STATES - 1)] += 0.8
        P[s, 1, s] += 0.2
        P[s, 0, max(s - 1, 0)] = 1.0
    return P


class BoxLine(_StepModel):
    """A :class:`~pbrl_bench.BoxModel`: a point on [-1, 1] (observations (N, 1) float) moved by
    ``0.5 · action``, actions Box [-1, 1] (1,); its data are 256 seeded random steps."""

    horizon = 5
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self) -> None:
        rng = np.random.default_rng(0)
        self.obs = rng.uniform(-1, 1, (256, 1))
        self.actions = rng.uniform(-1, 1, (256, 1)).astype(np.float32)
        self.next_obs = np.clip(self.obs + 0.5 * self.actions, -1, 1)

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.obs[rng.integers(len(self.obs), size=n)]

    branch_states = start_states

    def data_transitions(self, n: int | None, rng: np.random.Generator
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rows = np.arange(len(self.obs)) if n is None else rng.integers(len(self.obs), size=n)
        return self.obs[rows], self.actions[rows], self.next_obs[rows]

    def data_episodes(self) -> np.ndarray:
        """(256,) int64: the data's steps as 32 episodes of 8 consecutive steps."""
        return np.arange(len(self.obs), dtype=np.int64) // 8

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
        return np.clip(np.asarray(obs) + 0.5 * np.asarray(actions), -1, 1), np.zeros(len(obs), bool)
