"""How accurate a trial's models are (paper Fig. 6, App. C): the transition model against every
state transition, the preference model on random trajectory pairs. Both are percentages, 0–100,
measured in the trusted process against the true environment; NaN where the environment has no
tables (``tabular_mdp()``) or the model none (``P``)."""

from __future__ import annotations

import functools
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
    """What a trial's models are judged on, drawn once per trial: ``drawn``, ``2N`` sequences of
    uniform random states and actions of the horizon's length (pair ``i`` is rows ``i`` and
    ``N + i``), ``lengths`` (2N,) how far each is scored (to its first true end, the
    environment's own, whatever the ``oracle_cut`` reading), ``stays`` (2N,) bool, which of them
    continue in their end state (``termination: absorb``, cut at a true end), and
    ``first_wins`` (N,) bool, which of each pair has the higher true return (pairs of equal true
    return are not kept).

    The reward model is asked only about :attr:`steps`, every step of ``drawn`` and every stay
    after one, which follow from the random draws alone: where the true environment ends stays
    in this process."""

    env: Environment
    drawn: Trajectories
    lengths: np.ndarray
    stays: np.ndarray
    first_wins: np.ndarray

    @staticmethod
    def of(env: Environment, rng: np.random.Generator, absorbing: bool = False) -> AccuracyProbe | None:
        """The probe of ``env`` (``absorbing``: the trial's termination is ``absorb``), None when
        it has no tables."""
        mdp = env.tabular_mdp()
        if mdp is None:
            return None
        S, A, H = mdp.n_states, mdp.n_actions, env.horizon
        n = N_PAIRS * MAX_DRAWS
        drawn = Trajectories(rng.integers(0, S, size=(2 * n, H + 1)), rng.integers(0, A, size=(2 * n, H)),
                             np.full(2 * n, H), "simulated")
        scored, reasons = admissible(env, drawn)
        returns = true_returns(env, scored)
        gap = returns[:n] - returns[n:]
        kept = np.flatnonzero(gap != 0)[:N_PAIRS]
        rows = np.concatenate([kept, n + kept])
        ended = np.array([r is not None and r.startswith("true end") for r in reasons])
        return AccuracyProbe(env, drawn.take(rows), scored.lengths[rows], (absorbing & ended)[rows], gap[kept] > 0)

    @functools.cached_property
    def steps(self) -> Trajectories:
        """One-decision trajectories, ``(2N, H, 2)`` in row order: ``[i, k, 0]`` decision ``k`` of
        ``drawn[i]``, ``[i, k, 1]`` staying in its next state with the same action."""
        obs, actions = self.drawn.observations, self.drawn.actions
        took = np.stack([obs[:, :-1], obs[:, 1:]], axis=2)  # (2N, H, 2 observations, *obs)
        stay = np.stack([obs[:, 1:], obs[:, 1:]], axis=2)
        rows = np.stack([took, stay], axis=2).reshape(-1, 2, *obs.shape[2:])
        acts = np.repeat(actions[:, :, None], 2, axis=2).reshape(-1, 1, *actions.shape[2:])
        return Trajectories(rows, acts, np.ones(len(rows), np.int64), "simulated")

    def transitions(self, model: object) -> float:
        """The transition accuracy of ``model`` (NaN when it has no table ``P``)."""
        P = getattr(model, "P", None)
        mdp = self.env.tabular_mdp()
        if P is None or mdp is None:
            return float("nan")
        return transition_accuracy(mdp.P, mdp.terminal_mask, np.asarray(P))

    def predicted(self, returns_of: Callable[[Trajectories], np.ndarray]) -> np.ndarray:
        """(2N,) each drawn sequence's predicted return scored to its first true end, from
        ``returns_of(steps)`` (the reward model's mean over its members, one per step): its
        decisions up to ``lengths``, then, where it ``stays``, its last one's stay to the horizon."""
        n, H = self.drawn.actions.shape[:2]
        per_step = np.asarray(returns_of(self.steps), dtype=float).reshape(n, H, 2)
        taken = (per_step[..., 0] * (np.arange(H) < self.lengths[:, None])).sum(axis=1)
        last = np.maximum(self.lengths - 1, 0)
        stay = per_step[np.arange(n), last, 1] * (H - self.lengths)
        return taken + np.where(self.stays & (self.lengths > 0), stay, 0.0)

    def preferences(self, returns_of: Callable[[Trajectories], np.ndarray]) -> float:
        """The share of the pairs whose higher predicted return (:meth:`predicted`) is the higher
        true return, in percent; a predicted tie counts half."""
        if not len(self.first_wins):
            return float("nan")
        predicted = self.predicted(returns_of)
        gap = predicted[: len(self.first_wins)] - predicted[len(self.first_wins):]
        right = np.where(gap == 0, 0.5, (gap > 0) == self.first_wins)
        return float(100 * right.mean())
