"""The oracle: the only path from a query to a label, and the keeper of the budget."""

from __future__ import annotations

from typing import Any

import numpy as np

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import BudgetExceededError, PbrlBenchError
from pbrl_bench.api.labeller import Labeller
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories


def true_returns(env: Environment, trajectories: Trajectories) -> np.ndarray:
    """(N,) sum of the true step rewards over the decisions taken."""
    obs = trajectories.observations
    step_args = (obs[:, :-1], trajectories.actions, obs[:, 1:])
    if env.time_dependent_reward:
        t = np.broadcast_to(np.arange(trajectories.horizon), trajectories.mask.shape)
        steps = env.reward(*step_args, t=t)
    else:
        steps = env.reward(*step_args)
    return (steps * trajectories.mask).sum(axis=1)


def admissible(env: Environment, trajectories: Trajectories) -> tuple[Trajectories, list[str | None]]:
    """The part of each trajectory the true dynamics could produce, and why each was cut.

    A trajectory is cut before its first step that ``env.feasible`` rejects, and
    after its first step that ``env.terminal`` ends (nothing is scored past a true
    end). Returns the cut batch and per trajectory ``None`` or the reason, e.g.
    ``"infeasible decision 3"`` or ``"true end after decision 5"`` (1-based).
    """
    obs, mask = trajectories.observations, trajectories.mask
    steps = (obs[:, :-1], trajectories.actions, obs[:, 1:])
    bad = ~np.asarray(env.feasible(*steps), bool) & mask
    end = np.asarray(env.terminal(*steps), bool) & mask
    horizon = trajectories.horizon
    first_bad = np.where(bad.any(axis=1), bad.argmax(axis=1), horizon)
    first_end = np.where(end.any(axis=1), end.argmax(axis=1) + 1, horizon)
    lengths = np.minimum(trajectories.lengths, np.minimum(first_bad, first_end))
    reasons: list[str | None] = []
    for i, n in enumerate(lengths):
        if n == trajectories.lengths[i]:
            reasons.append(None)
        elif n == first_end[i]:
            reasons.append(f"true end after decision {n}")
        else:
            reasons.append(f"infeasible decision {n + 1}")
    return trajectories.cut(lengths), reasons


class Oracle:
    """Counts and caps preference queries and logs each one with its provenance.

    ``n_queries`` is the count every table reports as ``N_p``. Asking for
    more than ``budget`` labels in total raises :class:`BudgetExceededError`
    and labels nothing. Each trajectory is scored (and shown to the labeller)
    only as far as the true dynamics could have produced it (:func:`admissible`);
    :meth:`scored` gives the pairs as they were judged, for the reward fit.
    Labels are 1 (first preferred), 0 (second) or 0.5 (equal).
    """

    def __init__(self, env: Environment, labeller: Labeller, budget: int, rng: np.random.Generator):
        self._env, self._labeller, self._rng = env, labeller, rng
        self.budget = budget
        self.n_queries = 0
        self.log: list[dict[str, Any]] = []

    @property
    def remaining(self) -> int:
        return self.budget - self.n_queries

    def label(self, pairs: PreferencePairs, round_index: int = 0) -> np.ndarray:
        """-> (N,) float labels: 1 when ``pairs.first[i]`` is preferred, 0 when ``pairs.second[i]``,
        0.5 when they are judged equal."""
        n = len(pairs)
        if n > self.remaining:
            raise BudgetExceededError(
                f"query {self.n_queries + n} exceeds the budget of {self.budget} preferences "
                f"({self.remaining} left, {n} asked)"
            )
        (first, first_cut), (second, second_cut) = (admissible(self._env, t) for t in (pairs.first, pairs.second))
        judged = PreferencePairs(first, second)
        returns = np.stack([true_returns(self._env, first), true_returns(self._env, second)], 1)
        labels = np.asarray(self._labeller.label(judged, returns, self._rng), dtype=float)
        if labels.shape != (n,) or not np.isin(labels, (0.0, 0.5, 1.0)).all():
            raise PbrlBenchError(
                f"labeller returned {labels.shape} labels outside {{0, 0.5, 1}}; expected ({n},) of 0, 0.5 or 1"
            )
        for i in range(n):
            self.log.append(
                {
                    "query": self.n_queries + i + 1,
                    "round": round_index,
                    "first_source": pairs.first.source,
                    "second_source": pairs.second.source,
                    "first": _describe(self._env, pairs.first, i),
                    "second": _describe(self._env, pairs.second, i),
                    "first_scored_decisions": int(first.lengths[i]),
                    "second_scored_decisions": int(second.lengths[i]),
                    "first_cut": first_cut[i],
                    "second_cut": second_cut[i],
                    "first_return": float(returns[i, 0]),
                    "second_return": float(returns[i, 1]),
                    "label": float(labels[i]),
                }
            )
        self.n_queries += n
        return labels

    def scored(self, pairs: PreferencePairs, absorbing: bool = False) -> PreferencePairs:
        """``pairs`` as the oracle judges them: each trajectory cut where the true dynamics could
        not have continued it (pure; no query is counted).

        absorbing: a trajectory that ended (in the data, the model, or at the true end the oracle
        cut it at) continues in its end state to the horizon (:meth:`Trajectories.absorbed`); one
        cut before an impossible step does not.
        """
        judged = []
        for trajectories in (pairs.first, pairs.second):
            cut, reasons = admissible(self._env, trajectories)
            if absorbing:
                cut = cut.absorbed(np.array([r is None or r.startswith("true end") for r in reasons]))
            judged.append(cut)
        return PreferencePairs(*judged)


def _describe(env: Environment, trajectories: Trajectories, i: int) -> dict[str, Any]:
    """Trajectory ``i`` as logged: its observations and actions, and each observation as the
    environment describes it (``Environment.describe``)."""
    length = int(trajectories.lengths[i])
    observations = trajectories.observations[i, : length + 1]
    return {
        "observations": np.asarray(observations).tolist(),
        "actions": np.asarray(trajectories.actions[i, :length]).tolist(),
        "described": [env.describe(obs) for obs in observations],
    }
