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


class Oracle:
    """Counts and caps preference queries and logs each one with its provenance.

    ``n_queries`` is the count every table reports as ``N_p``. Asking for
    more than ``budget`` labels in total raises :class:`BudgetExceededError`
    and labels nothing.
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
        """-> (N,) int labels, 1 when ``pairs.first[i]`` is preferred."""
        n = len(pairs)
        if n > self.remaining:
            raise BudgetExceededError(
                f"query {self.n_queries + n} exceeds the budget of {self.budget} preferences "
                f"({self.remaining} left, {n} asked)"
            )
        returns = np.stack([true_returns(self._env, pairs.first), true_returns(self._env, pairs.second)], 1)
        labels = np.asarray(self._labeller.label(pairs, returns, self._rng))
        if labels.shape != (n,) or not np.isin(labels, (0, 1)).all():
            raise PbrlBenchError(
                f"labeller returned {labels.shape} labels outside {{0, 1}}; expected ({n},) of 0/1"
            )
        labels = labels.astype(np.int64)
        for i in range(n):
            self.log.append(
                {
                    "query": self.n_queries + i + 1,
                    "round": round_index,
                    "first_source": pairs.first.source,
                    "second_source": pairs.second.source,
                    "first": _describe(self._env, pairs.first, i),
                    "second": _describe(self._env, pairs.second, i),
                    "first_return": float(returns[i, 0]),
                    "second_return": float(returns[i, 1]),
                    "label": int(labels[i]),
                }
            )
        self.n_queries += n
        return labels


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
