"""The elicitation-strategy contract and the context strategies work in."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np

from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import Featurizer, LearnedModel
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.mdp.rollout import rollout_gym
from pbrl_bench.models.uncertainty import preference_uncertainty

if TYPE_CHECKING:
    from pbrl_bench.models.reward import RewardEnsemble

Refit = Callable[[Trajectories, LearnedModel], LearnedModel]
"""(all transition data, previous model) -> the refit model."""


class ElicitationContext:
    """What an offline strategy may use when choosing queries; no ground truth.

    offline: the reward-free offline trajectories.
    model: the learned transition model (a :class:`~pbrl_bench.LearnedModel`).
    rewards: the reward ensemble fit on the preferences so far.
    learner: the trial's policy learner (for candidate policies).
    lambda_T, lambda_R: pessimism coefficients.
    rng: the strategy's own generator.
    absorbing: whether an episode's end state is absorbing to the horizon (``termination:
        absorb``); predicted returns then count it on every remaining decision.
    query_length: decisions per queried trajectory (``Environment.query_length``); ``None``:
        whole episodes. When set, ``offline`` holds the episodes cut into consecutive segments
        of this length, and ``simulate`` and ``OnlineContext.rollout`` run this many decisions.
    selection: the ``selection`` reading: ``per-query`` (a strategy that simulates draws fresh
        rollouts for each query of a batch, the models fixed within it) or ``per-batch`` (one
        simulation serves the whole batch).
    n_queries: queries counted against the budget so far (``N_p``; skipped ones included when
        the trial's ``count_skips`` is true).
    n_labels: answers the reward ensemble has been fit on (first, second or equal); a skipped
        query never counts here.
    skipped: the pairs the labeller skipped so far, in batches (one per labelled batch that had
        a skip), as the strategy asked them (a strategy may avoid asking them again); they carry no label and
        reach no reward fit.
    """

    def __init__(
        self,
        offline: Trajectories,
        model: LearnedModel,
        rewards: RewardEnsemble,
        learner: PolicyLearner,
        featurize: Featurizer,
        lambda_T: float,
        lambda_R: float,
        rng: np.random.Generator,
        absorbing: bool = False,
        query_length: int | None = None,
        selection: str = "per-query",
    ):
        self.offline, self.model, self.rewards, self.learner = offline, model, rewards, learner
        self._featurize = featurize
        self.lambda_T, self.lambda_R, self.rng, self.absorbing = lambda_T, lambda_R, rng, absorbing
        self.query_length, self.selection = query_length, selection
        self.n_queries = self.n_labels = 0
        self.skipped: list[PreferencePairs] = []
        self._warm: dict[Any, Policy] = {}

    def features(self, trajectories: Trajectories) -> np.ndarray:
        """(N, H, F) step features of a batch."""
        obs = trajectories.observations
        return self._featurize(obs[:, :-1], trajectories.actions, obs[:, 1:])

    def predicted_returns(self, trajectories: Trajectories) -> np.ndarray:
        """(E, N) return of each trajectory under each reward member."""
        if self.absorbing:
            trajectories = trajectories.absorbed()
        return self.rewards.returns(self.features(trajectories), trajectories.mask)

    def preference_uncertainty(self, pairs: PreferencePairs) -> np.ndarray:
        """u_P: (N,) ensemble disagreement on P(first ≻ second)."""
        return preference_uncertainty(
            self.predicted_returns(pairs.first), self.predicted_returns(pairs.second)
        )

    def optimize(self, objective: Objective, role: Any, rng: np.random.Generator | None = None) -> Policy:
        """Run the learner, warm-started from its last policy for ``role``; its seed comes from
        ``rng``, by default the strategy's generator."""
        seed = int((self.rng if rng is None else rng).integers(2**31))
        policy = self.learner.optimize(self.model, objective, warm_start=self._warm.get(role), seed=seed)
        self._warm[role] = policy
        return policy

    def candidate_policies(self, transition_coef: float) -> list[Policy]:
        """One policy per reward member, optimal for ``R_i + transition_coef·u_T`` in ``T_hat``.

        Sim-OPRL's near-optimal set uses ``-lambda_T``; PbOP's optimistic one ``+lambda_T``.
        """
        return [
            self.optimize(
                self.model.objective(self.rewards, member=i, transition_coef=transition_coef),
                role=("candidate", i, transition_coef),
            )
            for i in range(self.rewards.n_members)
        ]

    def simulate(self, policy: Policy, n: int) -> Trajectories:
        """``n`` rollouts of ``policy`` in the learned model from its start states, of
        ``query_length`` decisions when set (else the model's horizon)."""
        return self.model.simulate(policy, n, self.rng, horizon=self.query_length)

    def pessimistic_objective(self, lambda_R: float | None = None, lambda_T: float | None = None) -> Objective:
        """``R_hat − λ_R·u_R − λ_T·u_T``, the objective of the final policy."""
        lam_r = self.lambda_R if lambda_R is None else lambda_R
        lam_t = self.lambda_T if lambda_T is None else lambda_T
        return self.model.objective(self.rewards, lambda_R=lam_r, transition_coef=-lam_t)


class OnlineContext(ElicitationContext):
    """The context of an ``online`` strategy: adds the true environment's rollouts.

    env: a true ``gymnasium.Env`` (None in sealed mode, where ``rollout`` runs in the trusted
    process); ``rollout`` runs policies in it and ``add_experience`` refits the transition
    model on the new transitions (``refit(data, previous_model)``, which may warm-start from
    the previous model).
    """

    def __init__(self, *args: Any, env: gym.Env | None, refit: Refit, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.env = env
        self._refit = refit
        self.experience: list[Trajectories] = []

    def rollout(self, policy: Policy, n: int) -> Trajectories:
        """``n`` episodes of ``policy`` in the true environment from its resets (source
        ``"rollout"``), of ``query_length`` decisions when set (else the horizon)."""
        assert self.env is not None
        return rollout_gym([self.env], policy, n, self.query_length or self.model.horizon, self.rng)

    def add_experience(self, trajectories: Trajectories) -> None:
        """Add true-environment transitions and refit the transition model on all data."""
        self.experience.append(trajectories)
        data = Trajectories.concatenate([self.offline, *self.experience], "offline")
        self.model = self._refit(data, self.model)


class ElicitationStrategy(ABC):
    """Chooses which trajectory pairs to ask the oracle about.

    ``online`` strategies receive an :class:`OnlineContext` (the true env);
    offline ones an :class:`ElicitationContext`. Constructor arguments are
    the strategy's parameters (from the suite's ``strategy_params``).
    """

    online: ClassVar[bool] = False
    readings_used: ClassVar[frozenset[str] | None] = None
    """The harness's readings (``oracle_cut``, ``selection``) this strategy's queries can depend
    on; ``None``: all of them. A strategy that queries only recorded or true-environment
    trajectories is never cut, and one that draws no simulation per query ignores ``selection``.
    It tells which readings a trial archived before they were named ran under."""

    @abstractmethod
    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        """Return ``n_pairs`` queries."""

    def final_objective(self, context: ElicitationContext) -> Objective:
        """The objective of the policy reported after each checkpoint (pessimistic by default)."""
        return context.pessimistic_objective()
