"""The per-step reward a policy learner maximises, and the true reward of reference rows."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

StepReward = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(obs (N, ...), actions (N, ...), next obs (N, ...), decision index t (N,)) -> (N,) reward."""


@dataclass(frozen=True)
class Objective:
    """table: (S, A) expected step reward (enumerable models); fn: a :data:`StepReward`
    for models sampled step by step; terms: what the model needs to tabulate ``fn`` for
    a planner (a factored model's ``planning_tables``). At least one of table and fn is set."""

    table: np.ndarray | None = None
    fn: StepReward | None = None
    terms: Any = None


@dataclass(frozen=True)
class TrueReward:
    """The environment's true reward, handed to a learned model only for the
    ``pi-star-offline`` reference (never to a strategy).

    step: a :data:`StepReward`; table: the exact (S, A) or (S, A, S) reward of an
    enumerable environment (``TabularMDP.R``), else None.
    """

    step: StepReward
    table: np.ndarray | None = None
