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


def content_key(trajectories: Trajectories, row: int) -> bytes:
    """The contents of one trajectory (its observations and actions up to its length) as bytes."""
    n = int(trajectories.lengths[row])
    obs, act = trajectories.observations[row, : n + 1], trajectories.actions[row, :n]
    return np.int64(n).tobytes() + obs.tobytes() + act.tobytes()


def distinct_content_pairs(pool: Trajectories, candidates: np.ndarray) -> np.ndarray:
    """Drop candidate pairs (K, 2) whose two trajectories are identical, and repeats of a
    pair of trajectory contents (rollouts of near-deterministic policies often coincide)."""
    keys: dict[bytes, int] = {}
    content = np.array([keys.setdefault(content_key(pool, row), len(keys)) for row in range(len(pool))],
                       np.int64)
    a, b = content[candidates[:, 0]], content[candidates[:, 1]]
    pair_key = np.minimum(a, b) * len(keys) + np.maximum(a, b)
    _, first = np.unique(pair_key, return_index=True)
    keep = np.sort(first)
    return candidates[keep[a[keep] != b[keep]]]


def skipped_pairs(context: ElicitationContext) -> set[frozenset[bytes]]:
    """The pairs the labeller skipped so far, each as the unordered set of its two contents."""
    return {frozenset((content_key(batch.first, k), content_key(batch.second, k)))
            for batch in context.skipped for k in range(len(batch))}


def was_skipped(skipped: set[frozenset[bytes]], pool: Trajectories, i: int, j: int) -> bool:
    """Whether the pair of ``pool`` rows i and j (in either order) is one of ``skipped``."""
    return bool(skipped) and frozenset((content_key(pool, i), content_key(pool, j))) in skipped


def drop_skipped(context: ElicitationContext, pool: Trajectories, candidates: np.ndarray) -> np.ndarray:
    """``candidates`` (K, 2) without the pairs skipped before (``context.skipped``; same contents,
    either order), or all of them when every one was skipped. Unchanged when nothing was skipped."""
    skipped = skipped_pairs(context)
    if not skipped:
        return candidates
    keep = np.array([not was_skipped(skipped, pool, i, j) for i, j in candidates], bool)
    return candidates[keep] if keep.any() else candidates


def most_uncertain(
    context: ElicitationContext, pool: Trajectories, candidates: np.ndarray, n_pairs: int
) -> np.ndarray:
    """The ``n_pairs`` rows of ``candidates`` (K, 2) with the largest u_P (ties: first), leaving
    out the pairs the labeller skipped before (``drop_skipped``).

    Only the pool rows that appear in ``candidates`` are featurised and scored.
    """
    candidates = drop_skipped(context, pool, candidates)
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
