"""The harness's strategy contexts (the contracts: :mod:`pbrl_bench.api.strategy`).

A context is built once per trial, on the strategy's side (the trial's process, or its sealed
worker). The strategy only reads it; the harness changes it through :meth:`TrialContext.record`
(the counts after each labelled part) and :meth:`TrialContext.rewards_as` (a preview's reward
ensemble), and an online strategy through its own :meth:`TrialOnlineContext.add_experience`.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import Featurizer, LearnedModel
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.strategy import CANDIDATE_STARTS, ElicitationContext, OnlineContext
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.mdp.rollout import rollout_gym
from pbrl_bench.models.reward import RewardEnsemble
from pbrl_bench.models.uncertainty import preference_uncertainty

Refit = Callable[[Trajectories, LearnedModel], LearnedModel]
"""(all transition data, previous model) -> the refit model."""


@dataclass(frozen=True)
class ContextParts:
    """What a strategy's context is built from, in the trial's process or in its sealed worker.

    offline: the queryable trajectories (the dataset, or its segments of ``query_length``
    steps); model: the learned transition model; rewards: the reward ensemble; learner: the
    trial's policy learner; featurize: (obs, actions, next obs) -> reward features; lambda_T,
    lambda_R: the pessimism coefficients; rng: the strategy's stream; absorbing: ends absorb
    (``termination: absorb``); selection: ``per-query`` or ``per-batch``.
    """

    offline: Trajectories
    model: LearnedModel
    rewards: RewardEnsemble
    learner: PolicyLearner
    featurize: Featurizer
    lambda_T: float
    lambda_R: float
    rng: np.random.Generator
    absorbing: bool = False
    query_length: int | None = None
    selection: str = "per-query"


def _kept(name: str) -> property:
    """A read-only property of the attribute ``_<name>``."""
    return property(lambda self: getattr(self, f"_{name}"))


class TrialContext(ElicitationContext):
    """An offline strategy's context in a trial. ``featurize``: the environment's featurizer;
    the others as :class:`~pbrl_bench.ElicitationContext` names them."""

    offline = _kept("offline")
    model = _kept("model")
    rewards = _kept("rewards")
    learner = _kept("learner")
    lambda_T = _kept("lambda_T")
    lambda_R = _kept("lambda_R")
    rng = _kept("rng")
    absorbing = _kept("absorbing")
    query_length = _kept("query_length")
    selection = _kept("selection")
    n_queries = _kept("n_queries")
    n_labels = _kept("n_labels")

    def __init__(self, parts: ContextParts):
        self._offline, self._model, self._rewards = parts.offline, parts.model, parts.rewards
        self._learner = parts.learner
        self._featurize = parts.featurize
        self._lambda_T, self._lambda_R, self._rng = parts.lambda_T, parts.lambda_R, parts.rng
        self._absorbing, self._query_length, self._selection = parts.absorbing, parts.query_length, parts.selection
        self._n_queries = self._n_labels = 0
        self._skipped: list[PreferencePairs] = []
        self._warm: dict[Hashable, Policy] = {}

    @property
    def skipped(self) -> tuple[PreferencePairs, ...]:
        return tuple(self._skipped)

    def record(self, skipped: PreferencePairs | None, answered: int, n_queries: int) -> None:
        """After a labelled part: the pairs skipped in it (as asked; ``None``: none), how many
        were answered, and the oracle's count after it."""
        if skipped is not None and len(skipped):
            self._skipped.append(skipped)
        self._n_labels += answered
        self._n_queries = n_queries

    @contextmanager
    def rewards_as(self, ensemble: RewardEnsemble) -> Iterator[None]:
        """Within the block, the context's reward ensemble is ``ensemble`` (a preview's copy)."""
        own, self._rewards = self._rewards, ensemble
        try:
            yield
        finally:
            self._rewards = own

    def features(self, trajectories: Trajectories) -> np.ndarray:
        obs = trajectories.observations
        return self._featurize(obs[:, :-1], trajectories.actions, obs[:, 1:])

    def predicted_returns(self, trajectories: Trajectories) -> np.ndarray:
        if self._absorbing:
            trajectories = trajectories.absorbed()
        return self._rewards.returns(self.features(trajectories), trajectories.mask)

    def preference_uncertainty(self, pairs: PreferencePairs) -> np.ndarray:
        return preference_uncertainty(self.predicted_returns(pairs.first), self.predicted_returns(pairs.second))

    def optimize(self, objective: Objective, role: Hashable, rng: np.random.Generator | None = None) -> Policy:
        seed = int((self._rng if rng is None else rng).integers(2**31))
        policy = self._learner.optimize(self._model, objective, warm_start=self._warm.get(role), seed=seed)
        self._warm[role] = policy
        return policy

    def candidate_policies(self, transition_coef: float, start: str = "fresh") -> list[Policy]:
        if start not in CANDIDATE_STARTS:
            raise PbrlBenchError(f"candidate start must be one of {', '.join(CANDIDATE_STARTS)}, got {start!r}")
        if start == "final" and not self._learner.warm_start_kept:
            raise PbrlBenchError(f"candidate start 'final' needs a learner that keeps its warm starts "
                                 f"(warm_start_kept); {type(self._learner).__name__} trains them in place")
        policies = []
        for i in range(self._rewards.n_members):
            role = ("candidate", i, transition_coef)
            if role not in self._warm and start == "final" and "final" in self._warm:
                self._warm[role] = self._warm["final"]  # the learner leaves it as it was
            policies.append(self.optimize(
                self._model.objective(self._rewards, member=i, transition_coef=transition_coef), role=role))
        return policies

    def simulate(self, policy: Policy, n: int) -> Trajectories:
        return self._model.simulate(policy, n, self._rng, horizon=self._query_length)

    def pessimistic_objective(self, lambda_R: float | None = None, lambda_T: float | None = None) -> Objective:
        lam_r = self._lambda_R if lambda_R is None else lambda_R
        lam_t = self._lambda_T if lambda_T is None else lambda_T
        return self._model.objective(self._rewards, lambda_R=lam_r, transition_coef=-lam_t)


class TrialOnlineContext(TrialContext, OnlineContext):
    """An online strategy's context in an unsealed trial: ``env``, a true ``gymnasium.Env`` its
    rollouts run in; ``refit(data, previous_model)`` refits the transition model (it may
    warm-start from the previous one)."""

    def __init__(self, parts: ContextParts, env: gym.Env | None, refit: Refit):
        super().__init__(parts)
        self.env = env
        self._refit = refit
        self._experience: list[Trajectories] = []
        self._pending: list[Trajectories] = []

    @property
    def experience(self) -> tuple[Trajectories, ...]:
        return tuple(self._experience)

    def rollout(self, policy: Policy, n: int) -> Trajectories:
        trajectories = self._roll(policy, n)
        self._pending.append(trajectories)
        return trajectories

    def _roll(self, policy: Policy, n: int) -> Trajectories:
        """``n`` true-environment episodes of ``policy`` (the sealed worker asks the trusted process)."""
        assert self.env is not None
        return rollout_gym([self.env], policy, n, self._query_length or self._model.horizon, self._rng)

    def add_experience(self, trajectories: Trajectories | None = None) -> None:
        if trajectories is None:
            if not self._pending:
                return
            trajectories = Trajectories.concatenate(self._pending)
        self._pending = []
        self._experience.append(trajectories)
        data = Trajectories.concatenate([self._offline, *self._experience], "offline")
        self._model = self._refit(data, self._model)
