"""The per-step reward a policy learner maximises."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Objective:
    """table: (S, A) expected step reward (tabular models); fn: (obs (N, ...), actions
    (N, ...), next obs (N, ...), decision index t (N,)) -> (N,) for models whose states
    are not enumerable; terms: what the model needs to tabulate ``fn`` for a planner
    (``FactoredModel.planning_tables``). At least one of table and fn is set."""

    table: np.ndarray | None = None
    fn: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
    terms: Any = None
