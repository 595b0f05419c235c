"""An MDP given as tables: what an enumerable environment and an enumerable learned model
hand a planner (planning itself is :mod:`pbrl_bench.mdp.tabular`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TabularMDP:
    """A finite-horizon MDP with ``S`` states and ``A`` actions.

    P: (S, A, S) transition probabilities, rows sum to 1.
    R: (S, A) expected reward of a decision, or (S, A, S) reward of a transition.
    init: (S,) initial state distribution.
    horizon: number of decisions per episode.
    terminal: (S,) bool; an episode ends on entering a terminal state.
    """

    P: np.ndarray
    R: np.ndarray
    init: np.ndarray
    horizon: int
    terminal: np.ndarray | None = None

    @property
    def n_states(self) -> int:
        return int(self.P.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.P.shape[1])

    @property
    def terminal_mask(self) -> np.ndarray:
        return np.zeros(self.n_states, bool) if self.terminal is None else self.terminal

    def expected_reward(self, P: np.ndarray | None = None) -> np.ndarray:
        """(S, A) expected reward of a decision under transitions ``P`` (default: own)."""
        if self.R.ndim == 2:
            return self.R
        expected: np.ndarray = np.einsum("sat,sat->sa", self.P if P is None else P, self.R)
        return expected
