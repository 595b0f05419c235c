"""The strategy's half of a trial: its context, the reward fits and the policy each checkpoint
evaluates. It runs in the trial's process (unsealed) or in a sealed worker (sealed mode); the
loop reaches it through the calls below either way."""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pbrl_bench.api.labeller import skipped
from pbrl_bench.api.model import LearnedModel
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.registry import StrategyFactory
from pbrl_bench.api.strategy import ElicitationStrategy
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.experiment.context import ContextParts, TrialContext, TrialOnlineContext
from pbrl_bench.models.reward import RewardEnsemble


@dataclass(frozen=True)
class SideParts:
    """What a strategy's side is built from (a sealed worker is sent it whole): the strategy's
    ``factory`` and its ``params``, its context's parts, and the two streams of
    :class:`StrategySide`."""

    factory: StrategyFactory
    params: Mapping[str, Any]
    context: ContextParts
    bootstrap: np.random.Generator
    final: np.random.Generator

    def build(self, online_context: Callable[[ContextParts], TrialOnlineContext]) -> StrategySide:
        """The strategy and its context; an online strategy's context is ``online_context(parts)``
        (with the true environment in this process, or asking the trusted process in a worker)."""
        strategy = self.factory(**self.params)
        context = online_context(self.context) if strategy.online else TrialContext(self.context)
        return StrategySide(strategy, context, self.bootstrap, self.final)


class StrategySide:
    """A strategy and its context.

    bootstrap: the stream of the reward fits' bootstraps; final: the seeds of the checkpoint
    policies (a stream of its own, so how often a trial evaluates never changes its queries).
    """

    def __init__(self, strategy: ElicitationStrategy, context: TrialContext,
                 bootstrap: np.random.Generator, final: np.random.Generator):
        self.strategy, self.context, self.bootstrap, self.final = strategy, context, bootstrap, final
        self.firsts: list[Trajectories] = []
        self.seconds: list[Trajectories] = []
        self.labels: list[np.ndarray] = []
        self.evaluated: RewardEnsemble = context.rewards
        """The reward ensemble the last :meth:`policy` was optimised for."""

    @property
    def online(self) -> bool:
        """Whether the strategy is online (its context then has the true environment's rollouts)."""
        return bool(self.strategy.online)

    def model(self) -> LearnedModel:
        """The context's learned model now (an online strategy's refits replace it)."""
        return self.context.model

    def select(self, n_pairs: int) -> PreferencePairs:
        """The strategy's next ``n_pairs`` queries."""
        return self.strategy.select(self.context, n_pairs)

    def add(self, pairs: PreferencePairs, judged: PreferencePairs, labels: np.ndarray, n_queries: int) -> None:
        """Keep labelled ``pairs``, as far as the labels judged them (``judged``), for the reward
        fits; count them in the context (``n_queries``: the oracle's count after them) and tell
        the strategy their labels (:meth:`ElicitationStrategy.observe`)."""
        self.firsts.append(judged.first)
        self.seconds.append(judged.second)
        self.labels.append(labels)
        skips = np.flatnonzero(skipped(labels))
        self.context.record(pairs.take(skips) if len(skips) else None, len(pairs) - len(skips), n_queries)
        self.strategy.observe(self.context, pairs, labels)

    def refit(self) -> None:
        """Refit the context's reward ensemble on every answered label so far."""
        self._fit(self.context.rewards, self.bootstrap)

    def policy(self, preview: bool = False) -> Policy:
        """The strategy's final policy now. ``preview`` (``eval_pairs`` inside a batch): on a copy
        of the reward ensemble and of its bootstrap stream fit on the labels so far, so the
        strategy's own fits stay one per batch."""
        if not preview:
            self.evaluated = self.context.rewards
            return self._optimize()
        copied = copy.deepcopy(self.context.rewards)
        self._fit(copied, copy.deepcopy(self.bootstrap))
        self.evaluated = copied
        with self.context.rewards_as(copied):
            return self._optimize()

    def returns(self, trajectories: Trajectories) -> np.ndarray:
        """(N,) the mean over the members of the return each trajectory is predicted, by the reward
        ensemble the last :meth:`policy` was optimised for (the loop measures its accuracy)."""
        with self.context.rewards_as(self.evaluated):
            return np.asarray(self.context.predicted_returns(trajectories).mean(axis=0), dtype=float)

    def _optimize(self) -> Policy:
        objective = self.strategy.final_objective(self.context)
        return self.context.optimize(objective, role="final", rng=self.final)

    def _fit(self, ensemble: RewardEnsemble, rng: np.random.Generator) -> None:
        labels = np.concatenate(self.labels)
        answered = np.flatnonzero(~skipped(labels))
        first = Trajectories.concatenate(self.firsts).take(answered)
        second = Trajectories.concatenate(self.seconds).take(answered)
        ensemble.fit(self.context.features(first), first.mask, self.context.features(second), second.mask,
                     labels[answered], rng)
