"""The elicitation-strategy contract: the strategy, and the contexts it works in.

A trial is a loop of *ask* and *tell*: the harness asks the strategy for a batch
(:meth:`ElicitationStrategy.select`), the oracle labels it, and the harness tells the strategy
the labels of the pairs it chose (:meth:`ElicitationStrategy.observe`), then refits the reward
ensemble the context holds. The context is read-only to the strategy: the harness keeps it
(``pbrl_bench/experiment/context.py``), and nothing but its own methods changes it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Hashable
from typing import ClassVar

import numpy as np

from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import LearnedModel
from pbrl_bench.api.objective import Objective, RewardModel
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories

CANDIDATE_STARTS = ("fresh", "final")
"""Where a member's first candidate policy starts (:meth:`ElicitationContext.candidate_policies`)."""


class ElicitationContext(ABC):
    """What an offline strategy may use when choosing queries; no ground truth, nothing to set."""

    @property
    @abstractmethod
    def offline(self) -> Trajectories:
        """The reward-free offline trajectories; when ``query_length`` is set, the episodes cut
        into consecutive segments of that length."""

    @property
    @abstractmethod
    def model(self) -> LearnedModel:
        """The learned transition model (an online strategy's is refit by :meth:`OnlineContext.add_experience`)."""

    @property
    @abstractmethod
    def rewards(self) -> RewardModel:
        """The reward ensemble fit on every label so far."""

    @property
    @abstractmethod
    def learner(self) -> PolicyLearner:
        """The trial's policy learner (for candidate policies; see :meth:`optimize`)."""

    @property
    @abstractmethod
    def lambda_T(self) -> float:
        """The transition pessimism coefficient ``λ_T``."""

    @property
    @abstractmethod
    def lambda_R(self) -> float:
        """The reward pessimism coefficient ``λ_R``."""

    @property
    @abstractmethod
    def rng(self) -> np.random.Generator:
        """The strategy's own generator."""

    @property
    @abstractmethod
    def absorbing(self) -> bool:
        """Whether an episode's end state is absorbing to the horizon (``termination: absorb``);
        predicted returns then count it on every remaining decision."""

    @property
    @abstractmethod
    def query_length(self) -> int | None:
        """Decisions per queried trajectory (``Environment.query_length``); ``None``: whole episodes."""

    @property
    @abstractmethod
    def selection(self) -> str:
        """The ``selection`` reading: ``per-query`` (a strategy that simulates draws fresh rollouts
        for each query of a batch, the models fixed within it) or ``per-batch`` (one simulation
        serves the whole batch)."""

    @property
    @abstractmethod
    def n_queries(self) -> int:
        """Queries counted against the budget so far (``N_p``; skipped ones included when the
        trial's ``count_skips`` is true)."""

    @property
    @abstractmethod
    def n_labels(self) -> int:
        """Answers the reward ensemble has been fit on (first, second or equal; never a skip)."""

    @property
    @abstractmethod
    def skipped(self) -> tuple[PreferencePairs, ...]:
        """The pairs the labeller skipped so far, one batch per labelled batch that had a skip, as
        the strategy asked them; they carry no label and reach no reward fit."""

    @abstractmethod
    def features(self, trajectories: Trajectories) -> np.ndarray:
        """(N, H, F) step features of a batch."""

    @abstractmethod
    def predicted_returns(self, trajectories: Trajectories) -> np.ndarray:
        """(E, N) return of each trajectory under each reward member."""

    @abstractmethod
    def preference_uncertainty(self, pairs: PreferencePairs) -> np.ndarray:
        """u_P: (N,) ensemble disagreement on P(first ≻ second)."""

    @abstractmethod
    def optimize(self, objective: Objective, role: Hashable, rng: np.random.Generator | None = None) -> Policy:
        """Run the learner on ``objective`` in :attr:`model`, warm-started from its last policy for
        ``role`` (any hashable name of the policy's part, e.g. ``("candidate", i)``); its seed
        comes from ``rng``, by default the strategy's generator."""

    @abstractmethod
    def candidate_policies(self, transition_coef: float, start: str = "fresh") -> list[Policy]:
        """One policy per reward member, optimal for ``R_i + transition_coef·u_T`` in ``T_hat``
        (Sim-OPRL's near-optimal set uses ``-lambda_T``; PbOP's optimistic one ``+lambda_T``),
        each continuing its member's previous one. ``start``: where a member's first run starts,
        ``fresh`` (the learner's fresh run) or ``final`` (a warm start from the final policy as
        last optimised; fresh while there is none). ``final`` needs a learner whose
        ``warm_start_kept`` is true; with another it raises a one-line ``PbrlBenchError``."""

    @abstractmethod
    def simulate(self, policy: Policy, n: int) -> Trajectories:
        """``n`` rollouts of ``policy`` in the learned model from its start states, of
        ``query_length`` decisions when set (else the model's horizon)."""

    @abstractmethod
    def pessimistic_objective(self, lambda_R: float | None = None, lambda_T: float | None = None) -> Objective:
        """``R_hat − λ_R·u_R − λ_T·u_T`` in :attr:`model`, the objective of the final policy (the
        trial's coefficients where not given)."""


class OnlineContext(ElicitationContext):
    """The context of an ``online`` strategy: adds rollouts in the true environment (run by the
    trusted process in sealed mode) and the transition refits they feed."""

    @property
    @abstractmethod
    def experience(self) -> tuple[Trajectories, ...]:
        """The true-environment trajectories added to the transition data so far."""

    @abstractmethod
    def rollout(self, policy: Policy, n: int) -> Trajectories:
        """``n`` episodes of ``policy`` in the true environment from its resets (source
        ``"rollout"``), of ``query_length`` decisions when set (else the horizon)."""

    @abstractmethod
    def add_experience(self, trajectories: Trajectories | None = None) -> None:
        """Add true-environment transitions and refit the transition model on all the data.
        ``None``: every :meth:`rollout` of this context since the last add (none: no refit)."""


class ElicitationStrategy(ABC):
    """Chooses which trajectory pairs to ask the oracle about.

    ``online`` strategies receive an :class:`OnlineContext` (the true environment's rollouts);
    offline ones an :class:`ElicitationContext`. Constructor arguments are the strategy's
    parameters (from the suite's ``strategy_params``).
    """

    online: ClassVar[bool] = False
    readings_used: ClassVar[frozenset[str] | None] = None
    """The harness's readings (``oracle_cut``, ``selection``) this strategy's queries can depend
    on; ``None``: all of them. A strategy that queries only recorded or true-environment
    trajectories is never cut, and one that draws no simulation per query ignores ``selection``.
    It tells which readings a trial archived before they were named ran under."""

    @abstractmethod
    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        """Ask: return ``n_pairs`` queries."""

    def observe(self, context: ElicitationContext, pairs: PreferencePairs, labels: np.ndarray) -> None:
        """Tell: ``pairs`` (a part of the last batch :meth:`select` returned, as it returned them)
        have been labelled ``labels`` (N,) (1 first, 0 second, 0.5 equal, NaN skipped:
        :func:`pbrl_bench.skipped`); the context already counts them. Called once per labelled
        part, before the reward ensemble is refit; by default nothing."""
        return None

    def final_objective(self, context: ElicitationContext) -> Objective:
        """The objective of the policy reported after each checkpoint (pessimistic by default)."""
        return context.pessimistic_objective()
