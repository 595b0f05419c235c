"""The labeller contract."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from pbrl_bench.api.trajectories import PreferencePairs


class Labeller(ABC):
    """Turns query pairs into outcomes; only ever called by the :class:`~pbrl_bench.Oracle`.

    ``returns`` (N, 2) are the pairs' true returns, computed by the oracle from
    the environment's ground-truth reward (a human labeller ignores them and
    looks at the trajectories instead).
    """

    @abstractmethod
    def label(
        self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """-> (N,) in {0, 0.5, 1}: 1 when ``pairs.first[i]`` is preferred, 0 when ``pairs.second[i]``
        is, 0.5 when they are equal (the reward fit uses 0.5 as a soft label)."""
