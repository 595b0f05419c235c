"""Self-contained toy plugins the contract checks run against (never registered).

A check of a third-party strategy or learner must not depend on which
first-party plugins happen to be installed, so :mod:`pbrl_bench.testing`
brings its own: a 4-state chain environment, a count-based model family, a
deterministic labeller and an exact dynamic-programming learner. They are
handed to :func:`pbrl_bench.run_trial` as plugin objects (``plugins=``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from pbrl_bench.api.labeller import Labeller
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import EnumerableModel, LearnedModel, ModelFamily, ModelSpec
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.mdp.environment import Behaviour, TabularEnvironment, register_gym
from pbrl_bench.mdp.tabular import TabularEnv, TabularMDP, optimal_policy_of
from pbrl_bench.models.enumerable import TableModel

CHAIN_STATES, CHAIN_ACTIONS, CHAIN_HORIZON = 4, 2, 4
CHAIN_GYM_ID = "pbrl_bench/TestingChain-v0"
NAMES = {"environment": "testing-chain", "model": "testing-counts", "labeller": "testing-deterministic",
         "learner": "testing-dp"}
"""The names the toy plugins run under in a check's trial config."""


def chain_mdp() -> TabularMDP:
    """States 0..3 in a row; action 1 moves right w.p. 0.8 (else stays), action 0 moves left.
    The reward of a decision is its state's index (3 at the right end)."""
    P = np.zeros((CHAIN_STATES, CHAIN_ACTIONS, CHAIN_STATES))
    for s in range(CHAIN_STATES):
        right, left = min(s + 1, CHAIN_STATES - 1), max(s - 1, 0)
        P[s, 1, right] += 0.8
        P[s, 1, s] += 0.2
        P[s, 0, left] = 1.0
    R = np.repeat(np.arange(CHAIN_STATES, dtype=float)[:, None], CHAIN_ACTIONS, axis=1)
    return TabularMDP(P, R, np.eye(CHAIN_STATES)[0], CHAIN_HORIZON)


def make_chain_gym_env() -> gym.Env:
    return TabularEnv(chain_mdp())


class ChainEnvironment(TabularEnvironment):
    """The toy chain; its ``paper`` dataset is 30 episodes of uniformly random actions."""

    horizon = CHAIN_HORIZON
    r_max = float(CHAIN_STATES - 1)
    feature_dim = CHAIN_STATES
    gym_id = CHAIN_GYM_ID
    defaults = {"transition_model": NAMES["model"], "labeller": NAMES["labeller"], "learner": NAMES["learner"]}

    def build_mdp(self) -> TabularMDP:
        return chain_mdp()

    def behaviour(self, variant: str) -> tuple[Behaviour, int]:
        return (lambda observations, t, rng: int(rng.integers(CHAIN_ACTIONS))), 30


class CountsFamily(ModelFamily):
    """Maximum-likelihood transition counts (unvisited rows stay put); ``u_T`` is
    ``r_max / (1 + visits)``."""

    observation_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)
    action_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)

    def fit(self, data: Trajectories, spec: ModelSpec, seed: int, previous: LearnedModel | None = None,
            cache_dir: Path | None = None) -> TableModel:
        S, A = int(spec.observation_space.n), int(spec.action_space.n)  # type: ignore[attr-defined]
        counts = np.zeros((S, A, S))
        mask = data.mask
        np.add.at(counts, (data.observations[:, :-1][mask], data.actions[mask], data.observations[:, 1:][mask]), 1)
        visits = counts.sum(axis=-1)
        P = np.where(visits[..., None] > 0, counts / np.maximum(visits, 1)[..., None], np.eye(S)[:, None, :])
        init = np.bincount(data.observations[:, 0].astype(int), minlength=S) / len(data)
        return TableModel(P, init, np.zeros(S, bool), spec.r_max / (1.0 + visits), spec.horizon, spec.featurize,
                          spec.feature_of)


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


def toy_plugins(**overrides: Any) -> dict[str, Any]:
    """``{kind: factory}`` of the toy plugins for ``run_trial(plugins=...)``, with ``overrides``."""
    return {"environment": ChainEnvironment, "model": CountsFamily, "labeller": DeterministicLabeller,
            "learner": ExactDP, **overrides}


register_gym(CHAIN_GYM_ID, "pbrl_bench.testing.toy:make_chain_gym_env")
