"""Labeller plugins: simulated experts answering from the true return."""

from __future__ import annotations

import numpy as np

from pbrl_bench import Labeller, PreferencePairs, hookimpl


class BradleyTerry(Labeller):
    """``P(τ1 ≻ τ2) = σ(β·(R(τ1) − R(τ2)))``, sampled from the oracle's generator."""

    def __init__(self, beta: float = 1.0):
        self.beta = beta

    def label(self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        p_first = 0.5 * (1.0 + np.tanh(0.5 * self.beta * (returns[:, 0] - returns[:, 1])))
        return (rng.random(len(returns)) < p_first).astype(np.int64)


class Deterministic(Labeller):
    """``1[R(τ1) > R(τ2)]``; equal returns are settled by a fair coin."""

    def label(self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        coin = rng.random(len(returns)) < 0.5
        return np.where(returns[:, 0] == returns[:, 1], coin, returns[:, 0] > returns[:, 1]).astype(
            np.int64
        )


@hookimpl
def pbrl_bench_labellers():
    return {"bradley-terry": BradleyTerry, "deterministic": Deterministic}
