"""Choosing pairs out of a pool of trajectories."""

from __future__ import annotations

import numpy as np

from pbrl_bench import ElicitationContext, PreferencePairs, Trajectories, preference_uncertainty


def pair_up(pool: Trajectories, index: np.ndarray) -> PreferencePairs:
    """index: (N, 2) rows of ``pool`` -> the N pairs."""
    return PreferencePairs(pool.take(index[:, 0]), pool.take(index[:, 1]))


def with_uncertainty(context: ElicitationContext, pairs: PreferencePairs) -> PreferencePairs:
    """``pairs`` with their preference uncertainty as the reason they were asked (``{"u_P": (N,)}``)."""
    return PreferencePairs(pairs.first, pairs.second, {"u_P": context.preference_uncertainty(pairs)})


def cross_group_pairs(groups: np.ndarray) -> np.ndarray:
    """(K, 2) every unordered pair (i < j) of pool rows whose ``groups`` (M,) differ."""
    i, j = np.triu_indices(len(groups), k=1)
    keep = groups[i] != groups[j]
    return np.stack([i[keep], j[keep]], axis=1)


def distinct_content_pairs(pool: Trajectories, candidates: np.ndarray) -> np.ndarray:
    """Drop candidate pairs (K, 2) whose two trajectories are identical, and repeats of a
    pair of trajectory contents (rollouts of near-deterministic policies often coincide)."""
    keys = {}
    content = np.empty(len(pool), np.int64)
    for row in range(len(pool)):
        n = int(pool.lengths[row])
        key = (pool.observations[row, : n + 1].tobytes(), pool.actions[row, :n].tobytes())
        content[row] = keys.setdefault(key, len(keys))
    a, b = content[candidates[:, 0]], content[candidates[:, 1]]
    pair_key = np.minimum(a, b) * len(keys) + np.maximum(a, b)
    _, first = np.unique(pair_key, return_index=True)
    keep = np.sort(first)
    return candidates[keep[a[keep] != b[keep]]]


def most_uncertain(
    context: ElicitationContext, pool: Trajectories, candidates: np.ndarray, n_pairs: int
) -> np.ndarray:
    """The ``n_pairs`` rows of ``candidates`` (K, 2) with the largest u_P (ties: first).

    Only the pool rows that appear in ``candidates`` are featurised and scored.
    """
    rows, position = np.unique(candidates, return_inverse=True)
    position = position.reshape(candidates.shape)
    returns = context.predicted_returns(pool.take(rows))
    u = preference_uncertainty(returns[:, position[:, 0]], returns[:, position[:, 1]])
    order = np.argsort(-u, kind="stable")
    return candidates[order[:n_pairs]]


def policy_rollout_pool(rollouts: list[Trajectories]) -> tuple[Trajectories, np.ndarray]:
    """Stack per-policy rollouts; returns (pool, group (M,) = index of the policy)."""
    groups = np.concatenate([np.full(len(r), k) for k, r in enumerate(rollouts)])
    return Trajectories.concatenate(rollouts), groups
