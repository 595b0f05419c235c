"""The oracle: the only path from a query to a label, and the keeper of the budget."""

from __future__ import annotations

from typing import Any

import numpy as np

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import BudgetExceededError, PbrlBenchError
from pbrl_bench.api.labeller import EQUAL, FIRST, SECOND, Labeller, Queries, answer_names, skipped
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.experiment.evaluation import reference_values, true_step_rewards

ASK_LIMIT = 10
"""With ``count_skips`` false, the oracle asks at most ``ASK_LIMIT · budget`` queries in all (a
labeller that skips everything must not keep a trial asking forever)."""


CUTS = ("true-end", "feasible")
"""The ``oracle_cut`` reading: score a trajectory as generated up to its first true end
(``true-end``), or also cut it before its first step the true dynamics could not take
(``feasible``)."""


def first_infeasible(env: Environment, trajectories: Trajectories) -> np.ndarray:
    """(N,) int: the 0-based index of each trajectory's first step ``env.feasible`` rejects, or
    ``-1`` when the true dynamics could take every step."""
    obs, mask = trajectories.observations, trajectories.mask
    bad = ~np.asarray(env.feasible(obs[:, :-1], trajectories.actions, obs[:, 1:]), bool) & mask
    return np.where(bad.any(axis=1), bad.argmax(axis=1), -1)


def admissible(env: Environment, trajectories: Trajectories, cut: str = "true-end"
               ) -> tuple[Trajectories, list[str | None]]:
    """The part of each trajectory the oracle scores, and why each was cut.

    A trajectory is cut after its first step that ``env.terminal`` ends (nothing is scored past
    a true end), and with ``cut="feasible"`` also before its first step that ``env.feasible``
    rejects. Returns the cut batch and per trajectory ``None`` or the reason, e.g.
    ``"infeasible decision 3"`` or ``"true end after decision 5"`` (1-based).
    """
    obs, mask = trajectories.observations, trajectories.mask
    end = np.asarray(env.terminal(obs[:, :-1], trajectories.actions, obs[:, 1:]), bool) & mask
    horizon = trajectories.horizon
    bad = first_infeasible(env, trajectories) if cut == "feasible" else np.full(len(trajectories), -1)
    first_bad = np.where(bad >= 0, bad, horizon)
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

    ``n_queries`` is the count every table reports as ``N_p``: every query asked when
    ``count_skips`` (the default, as B-Pref), else only the answered ones (labels other than
    :data:`~pbrl_bench.api.labeller.SKIP`); then at most ``ASK_LIMIT · budget`` queries are
    asked in all. Asking for more than :attr:`remaining` raises :class:`BudgetExceededError`
    and labels nothing. Each trajectory is scored (and shown to the labeller) as generated, up
    to its first true end, and with ``cut="feasible"`` only as far as the true dynamics could
    have produced it (:func:`admissible`); :meth:`scored` gives the pairs as they were judged,
    for the reward fit; the log records each trajectory's first infeasible step either way.
    Labels are 1 (first preferred), 0 (second), 0.5 (equal) or NaN (skipped).

    references: ``(random, optimal)`` true policy values, the labellers' return scale
        (:class:`~pbrl_bench.api.labeller.Queries`); computed from ``env`` when not given.
    """

    def __init__(self, env: Environment, labeller: Labeller, budget: int, rng: np.random.Generator,
                 count_skips: bool = True, references: tuple[float, float] | None = None,
                 cut: str = "true-end"):
        if cut not in CUTS:
            raise PbrlBenchError(f"oracle_cut must be one of {', '.join(CUTS)}, got {cut!r}")
        self._env, self._labeller, self._rng, self.cut = env, labeller, rng, cut
        self.budget, self.count_skips = budget, count_skips
        self.ask_limit = budget if count_skips else ASK_LIMIT * budget
        self._references = references
        self.n_queries = 0
        self.n_asked = 0
        self.log: list[dict[str, Any]] = []

    @property
    def remaining(self) -> int:
        """Queries that may still be asked: the budget left, and the ask limit left."""
        return min(self.budget - self.n_queries, self.ask_limit - self.n_asked)

    @property
    def references(self) -> tuple[float, float]:
        """``(random, optimal)``: true values of the uniform-random and the optimal policy."""
        if self._references is None:
            refs = reference_values(self._env)
            self._references = (refs.random, refs.optimal)
        return self._references

    def label(self, pairs: PreferencePairs, round_index: int = 0) -> np.ndarray:
        """-> (N,) float labels: 1 when ``pairs.first[i]`` is preferred, 0 when ``pairs.second[i]``,
        0.5 when they are judged equal, NaN when the labeller skipped the query."""
        n = len(pairs)
        if n > self.budget - self.n_queries:
            raise BudgetExceededError(
                f"query {self.n_queries + n} exceeds the budget of {self.budget} preferences "
                f"({self.budget - self.n_queries} left, {n} asked)"
            )
        if n > self.remaining:
            raise BudgetExceededError(
                f"query {self.n_asked + n} exceeds the limit of {self.ask_limit} queries asked when skips "
                f"are not counted ({self.remaining} left, {n} asked)"
            )
        (first, first_cut), (second, second_cut) = (admissible(self._env, t, self.cut)
                                                    for t in (pairs.first, pairs.second))
        infeasible = [first_infeasible(self._env, t) for t in (pairs.first, pairs.second)]
        steps = np.stack([true_step_rewards(self._env, first), true_step_rewards(self._env, second)], 1)
        queries = Queries(PreferencePairs(first, second, pairs.reasons), steps, *self.references)
        returns = queries.returns
        labels = np.asarray(self._labeller.answer(queries, self._rng), dtype=float)
        if labels.shape != (n,) or not (np.isin(labels, (FIRST, SECOND, EQUAL)) | skipped(labels)).all():
            raise PbrlBenchError(
                f"labeller returned {labels.shape} labels outside {{0, 0.5, 1, nan}}; "
                f"expected ({n},) of 0, 0.5, 1 or nan (skip)"
            )
        names = answer_names(labels)
        for i in range(n):
            counted = self.count_skips or names[i] != "skip"
            self.n_asked += 1
            self.n_queries += counted
            self.log.append(
                {
                    "query": self.n_asked,
                    "round": round_index,
                    "first_source": pairs.first.source,
                    "second_source": pairs.second.source,
                    "first": _describe(self._env, pairs.first, i),
                    "second": _describe(self._env, pairs.second, i),
                    "first_scored_decisions": int(first.lengths[i]),
                    "second_scored_decisions": int(second.lengths[i]),
                    "first_cut": first_cut[i],
                    "second_cut": second_cut[i],
                    "first_infeasible": _decision(infeasible[0][i]),
                    "second_infeasible": _decision(infeasible[1][i]),
                    "first_return": float(returns[i, 0]),
                    "second_return": float(returns[i, 1]),
                    "label": None if names[i] == "skip" else float(labels[i]),
                    "answer": names[i],
                    "counted": bool(counted),
                    "n_prefs": self.n_queries,
                    "reasons": {name: float(scores[i]) for name, scores in pairs.reasons.items()},
                }
            )
        return labels

    def scored(self, pairs: PreferencePairs, absorbing: bool = False) -> PreferencePairs:
        """``pairs`` as the oracle judges them: each trajectory cut as :func:`admissible` cuts it
        (pure; no query is counted).

        absorbing: a trajectory that ended (in the data, the model, or at the true end the oracle
        cut it at) continues in its end state to the horizon (:meth:`Trajectories.absorbed`); one
        cut before an impossible step does not.
        """
        judged = []
        for trajectories in (pairs.first, pairs.second):
            cut, reasons = admissible(self._env, trajectories, self.cut)
            if absorbing:
                cut = cut.absorbed(np.array([r is None or r.startswith("true end") for r in reasons]))
            judged.append(cut)
        return PreferencePairs(judged[0], judged[1])


def _decision(index: int) -> int | None:
    """A 0-based step index (``-1``: none) as the logged 1-based decision, or ``None``."""
    return None if index < 0 else int(index) + 1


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
