"""How accurate a trial's models are (paper Fig. 6, App. C): the transition model against every
state transition, the preference model on random trajectory pairs. Both are percentages, 0–100,
measured in the trusted process against the true environment; NaN where the environment has no
tables (``tabular_mdp()``) or the model none (``P``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.evaluation import true_returns
from pbrl_bench.experiment.oracle import admissible

N_PAIRS = 100
"""Random pairs the preference model is judged on (the paper's 100)."""
MAX_DRAWS = 50
"""Pairs drawn per pair kept, at most: a drawn pair whose true returns tie is drawn again."""


def transition_accuracy(true_P: np.ndarray, terminal: np.ndarray, model_P: np.ndarray) -> float:
    """The mean over every (s, a) of a non-terminal ``s`` of ``Σ_s' min(P̂, P)`` (``1 − TV``: for
    deterministic dynamics, the model's probability of the true next state), in percent.

    true_P, model_P: (S, A, S); terminal: (S,) bool (their transitions are never taken)."""
    overlap = np.minimum(true_P, model_P).sum(axis=-1)[~terminal]
    return float(100 * overlap.mean())


@dataclass(frozen=True)
class AccuracyProbe:
    """What a trial's models are judged on, drawn once per trial: ``first`` and ``second``,
    random pairs as the oracle would score them (each a sequence of uniform random states and
    actions of the horizon's length, cut at its first true end), and ``first_wins`` (N,) bool,
    which of each pair has the higher true return (pairs of equal true return are not kept)."""

    env: Environment
    first: Trajectories
    second: Trajectories
    first_wins: np.ndarray

    @staticmethod
    def of(env: Environment, rng: np.random.Generator, cut: str = "true-end") -> AccuracyProbe | None:
        """The probe of ``env`` (its oracle's ``cut``), None when it has no tables."""
        mdp = env.tabular_mdp()
        if mdp is None:
            return None
        S, A, H = mdp.n_states, mdp.n_actions, env.horizon
        n = N_PAIRS * MAX_DRAWS

        def draw() -> Trajectories:
            obs = rng.integers(0, S, size=(n, H + 1))
            return admissible(env, Trajectories(obs, rng.integers(0, A, size=(n, H)), np.full(n, H), "simulated"),
                              cut)[0]

        first, second = draw(), draw()
        gap = true_returns(env, first) - true_returns(env, second)
        kept = np.flatnonzero(gap != 0)[:N_PAIRS]
        return AccuracyProbe(env, first.take(kept), second.take(kept), gap[kept] > 0)

    def transitions(self, model: object) -> float:
        """The transition accuracy of ``model`` (NaN when it has no table ``P``)."""
        P = getattr(model, "P", None)
        mdp = self.env.tabular_mdp()
        if P is None or mdp is None:
            return float("nan")
        return transition_accuracy(mdp.P, mdp.terminal_mask, np.asarray(P))

    def preferences(self, predicted_returns: Callable[[Trajectories], np.ndarray]) -> float:
        """The share of the pairs whose higher predicted return (``predicted_returns``: (N,) the
        reward model's mean over its members) is the higher true return, in percent; a
        predicted tie counts half."""
        if not len(self.first_wins):
            return float("nan")
        gap = predicted_returns(self.first) - predicted_returns(self.second)
        right = np.where(gap == 0, 0.5, (gap > 0) == self.first_wins)
        return float(100 * right.mean())
