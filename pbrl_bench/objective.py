"""The per-step reward a policy learner maximises."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Objective:
    """table: (S, A) expected step reward (tabular models); fn: (obs (N, ...), actions
    (N, ...)) -> (N,) for models whose states are not enumerable. At least one is set."""

    table: np.ndarray | None = None
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
