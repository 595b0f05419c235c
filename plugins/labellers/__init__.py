"""Labeller plugins: simulated experts answering from the true return, and B-Pref's teachers."""

from __future__ import annotations

import numpy as np

from pbrl_bench import Labeller, PbrlBenchError, PreferencePairs, hookimpl

from .bpref import PRESETS, BPref, p_first
from .human import HumanTerminal
from .web import HumanWeb

TIES = ("sample", "equal")


def _check_ties(ties: str) -> str:
    if ties not in TIES:
        raise PbrlBenchError(f"labeller ties must be one of {', '.join(TIES)}, got {ties!r}")
    return ties


class BradleyTerry(Labeller):
    """``P(τ1 ≻ τ2) = σ(β·(R(τ1) − R(τ2)))``, sampled from the oracle's generator (the paper's).

    ties: ``"sample"`` (the paper: an exact tie is a coin flip) or ``"equal"`` (an exact tie
    is labelled 0.5, the expected label; a draw is still made, so the stream is unchanged).
    """

    def __init__(self, beta: float = 1.0, ties: str = "sample"):
        self.beta, self.ties = beta, _check_ties(ties)

    def label(self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        labels = (rng.random(len(returns)) < p_first(self.beta, returns[:, 0] - returns[:, 1])).astype(float)
        if self.ties == "equal":
            labels[returns[:, 0] == returns[:, 1]] = 0.5
        return labels


class Deterministic(Labeller):
    """``1[R(τ1) > R(τ2)]``; equal returns are labelled 0.5 (``ties="equal"``, the default) or
    settled by a fair coin (``ties="sample"``)."""

    def __init__(self, ties: str = "equal"):
        self.ties = _check_ties(ties)

    def label(self, pairs: PreferencePairs, returns: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        coin = (rng.random(len(returns)) < 0.5).astype(float)
        tie = 0.5 if self.ties == "equal" else coin
        return np.where(returns[:, 0] == returns[:, 1], tie, (returns[:, 0] > returns[:, 1]).astype(float))


@hookimpl
def pbrl_bench_labellers():
    return {"bradley-terry": BradleyTerry, "deterministic": Deterministic, "bpref": BPref, **PRESETS,
            "human": HumanWeb, "human-terminal": HumanTerminal}
