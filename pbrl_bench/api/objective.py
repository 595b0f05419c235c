"""The per-step reward a policy learner maximises, and the true reward of reference rows."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

StepReward = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(obs (N, ...), actions (N, ...), next obs (N, ...), decision index t (N,)) -> (N,) reward."""


class RewardModel(Protocol):
    """A learned reward ensemble as objectives and strategies read it (the harness's is
    ``pbrl_bench.RewardEnsemble``). n_members: ``E``; n_fits: how often it has been fit."""

    n_members: int
    n_fits: int

    def step_rewards(self, feats: np.ndarray) -> np.ndarray:
        """feats (..., F) -> (E, ...) reward of each member."""
        ...

    def returns(self, feats: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """feats (N, H, F), mask (N, H) -> (E, N) predicted return of each member."""
        ...


@dataclass(frozen=True)
class ObjectiveTerms:
    """What an objective pays, ``R − lambda_R·u_R + transition_coef·u_T``: R the true reward
    ``base`` (reference rows) or member ``member`` of ``rewards`` (their mean when None). The
    arguments of ``LearnedModel.objective``, gathered (``pbrl_bench.ObjectiveRecipe``)."""

    member: int | None = None
    lambda_R: float = 0.0
    transition_coef: float = 0.0
    base: TrueReward | None = None
    rewards: RewardModel | None = None


@dataclass(frozen=True)
class Objective:
    """table: (S, A) expected step reward (enumerable models); fn: a :data:`StepReward`
    for models sampled step by step; terms: what it pays, for a model that tabulates ``fn``
    for a planner (a factored model's ``planning_tables``). At least one of table and fn is set."""

    table: np.ndarray | None = None
    fn: StepReward | None = None
    terms: ObjectiveTerms | None = None


@dataclass(frozen=True)
class TrueReward:
    """The environment's true reward, handed to a learned model only for the
    ``pi-star-offline`` reference (never to a strategy).

    step: a :data:`StepReward`; table: the exact (S, A) or (S, A, S) reward of an
    enumerable environment (``TabularMDP.R``), else None.
    """

    step: StepReward
    table: np.ndarray | None = None
