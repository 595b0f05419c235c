"""The labeller contract: what a labeller is asked and how it answers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pbrl_bench.api.trajectories import PreferencePairs

FIRST, SECOND, EQUAL = 1.0, 0.0, 0.5
"""Labels: ``pairs.first[i]`` preferred, ``pairs.second[i]`` preferred, equal (a soft label)."""
SKIP = float("nan")
"""The label of a skipped query: no label; the pair is not used by the reward fit."""
ANSWERS = {FIRST: "first", SECOND: "second", EQUAL: "equal"}


def skipped(labels: np.ndarray) -> np.ndarray:
    """labels (N,) -> (N,) bool: the queries answered :data:`SKIP`."""
    mask: np.ndarray = np.isnan(np.asarray(labels, dtype=float))
    return mask


def answer_names(labels: np.ndarray) -> list[str]:
    """labels (N,) -> ``"first"``, ``"second"``, ``"equal"`` or ``"skip"`` per query."""
    return ["skip" if np.isnan(v) else ANSWERS[float(v)] for v in np.asarray(labels, dtype=float)]


@dataclass(frozen=True)
class Queries:
    """``N`` queries as the oracle puts them to a labeller.

    pairs: the trajectories as far as the oracle scores them (cut at a true end, and under the
        ``oracle_cut: feasible`` reading at an infeasible step), with the strategy's ``reasons``.
    step_rewards: (N, 2, H) true reward of each decision of ``first[i]`` (``[:, 0]``) and
        ``second[i]`` (``[:, 1]``); 0 past a trajectory's scored length.
    random_return, optimal_return: the true values of the uniform-random and the optimal
        policy (the 0 and 100 of the score): the environment's return scale.
    """

    pairs: PreferencePairs
    step_rewards: np.ndarray
    random_return: float
    optimal_return: float

    def __len__(self) -> int:
        return len(self.pairs)

    @property
    def returns(self) -> np.ndarray:
        """(N, 2) true returns of the pairs."""
        returns: np.ndarray = self.step_rewards.sum(axis=-1)
        return returns

    @property
    def return_range(self) -> float:
        """``optimal_return − random_return`` (return units)."""
        return self.optimal_return - self.random_return

    def normalised(self, returns: np.ndarray) -> np.ndarray:
        """``returns`` on the score's scale: 0 = the random policy's value, 1 = the optimal one's."""
        scores: np.ndarray = (np.asarray(returns) - self.random_return) / self.return_range
        return scores


class Labeller:
    """Turns queries into labels; only ever called by the :class:`~pbrl_bench.Oracle`.

    Implement :meth:`label` (judging by the true returns) or, for a labeller that needs more
    (per-step rewards, the environment's return scale, the trajectories themselves),
    :meth:`answer`. Labels are :data:`FIRST` (1), :data:`SECOND` (0), :data:`EQUAL` (0.5, a
    soft label the reward fit uses as such) or :data:`SKIP` (NaN: no label; the pair is not
    used by the reward fit, and counts against the budget unless the trial's
    ``count_skips`` is false).

    ``interactive``: a person answers (run with ``pbrl-bench elicit``, which passes
    ``answers`` (the answers file), ``environment`` (to show trajectories with its ``describe``
    and ``render_trajectory``) and ``budget``); the simulated-labeller contract checks do not
    apply.
    """

    interactive: ClassVar[bool] = False

    def answer(self, queries: Queries, rng: np.random.Generator) -> np.ndarray:
        """-> (N,) labels of ``queries``. Default: :meth:`label` of their pairs and true returns."""
        return self.label(queries.pairs, queries.returns, rng)

    def label(
        self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """returns: (N, 2) the pairs' true returns -> (N,) labels in {0, 0.5, 1, NaN}: 1 when
        ``pairs.first[i]`` is preferred, 0 when ``pairs.second[i]`` is, 0.5 when they are
        equal, NaN to skip."""
        raise NotImplementedError(f"labeller {type(self).__name__} implements neither label() nor answer()")
