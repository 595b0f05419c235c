"""Ensemble disagreement (numpy only): ``u_R``, ``u_P`` and the max-pairwise distance under both."""

from __future__ import annotations

import numpy as np


def max_pairwise(values: np.ndarray, reduce_axis: int | None = None) -> np.ndarray:
    """Max over member pairs of |v_i - v_j|, optionally summed (L1) over ``reduce_axis``.

    values: (E, ...) -> (...), or with ``reduce_axis`` (an axis of one member's array)
    that axis summed away. Pairs are visited one at a time through a single
    buffer of one member's size, so (5, 1440, 8, 1440) float32 needs one extra
    66 MB buffer, not an (E, E, ...) array.
    """
    best = None
    buffer = np.empty_like(values[0]) if len(values) > 1 else None
    for i in range(len(values)):
        for j in range(i + 1, len(values)):
            diff = np.abs(np.subtract(values[i], values[j], out=buffer), out=buffer)
            if reduce_axis is not None:
                diff = diff.sum(axis=reduce_axis)
            best = np.array(diff) if best is None else np.maximum(best, diff, out=best)
    if best is None:
        shape = list(values.shape[1:])
        if reduce_axis is not None:
            del shape[reduce_axis]
        return np.zeros(tuple(shape))
    return best


def reward_uncertainty(member_rewards: np.ndarray) -> np.ndarray:
    """u_R: (E, ...) member rewards -> (...) max pairwise |R_i - R_j|."""
    return max_pairwise(member_rewards)


def preference_uncertainty(first_returns: np.ndarray, second_returns: np.ndarray) -> np.ndarray:
    """u_P: (E, N), (E, N) member returns -> (N,) max pairwise gap of the members' P(first ≻ second)."""
    p = 0.5 * (1.0 + np.tanh(0.5 * (first_returns - second_returns)))
    return max_pairwise(p)
