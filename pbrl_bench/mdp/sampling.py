"""Inverse-CDF sampling: the one way the harness draws from categorical tables."""

from __future__ import annotations

import numpy as np


def inverse_cdf(probs: np.ndarray, u: np.ndarray | float) -> np.ndarray:
    """Index of the category of each uniform draw ``u`` under ``probs``.

    probs: (..., K) rows of probabilities (float32 rows that sum to 1 only up to
    rounding are fine: a draw past the last cumulative sum takes the last index);
    u: (...) uniforms in [0, 1). Returns (...) int64: the number of cumulative
    sums below ``u``, clipped to ``K - 1``.
    """
    probs = np.asarray(probs)
    u = np.asarray(u)
    below = np.cumsum(probs, axis=-1) < u[..., None]
    return np.minimum(below.sum(axis=-1), probs.shape[-1] - 1).astype(np.int64)
