"""OPRL (Shin et al. 2022): queries over trajectories of the offline dataset."""

from __future__ import annotations

import numpy as np

from pbrl_bench import ElicitationContext, ElicitationStrategy, PreferencePairs
from pbrl_bench_plugins.strategies.pairing import (
    most_uncertain,
    pair_up,
    skipped_pairs,
    was_skipped,
    with_uncertainty,
)


class OPRLUniform(ElicitationStrategy):
    """Two distinct offline trajectories drawn uniformly at random per query; a pair the
    labeller skipped before is drawn again (at most ``redraws`` times)."""

    online = False
    readings_used = frozenset()  # queries recorded episodes: never cut, no simulation
    redraws = 100

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        n = len(context.offline)
        skipped = skipped_pairs(context)
        index = []
        for _ in range(n_pairs):
            pair = context.rng.choice(n, size=2, replace=False)
            for _ in range(self.redraws):
                if not was_skipped(skipped, context.offline, *pair):
                    break
                pair = context.rng.choice(n, size=2, replace=False)
            index.append(pair)
        return pair_up(context.offline, np.stack(index))


class OPRLUncertainty(ElicitationStrategy):
    """Per query: draw ``pool_size`` offline trajectories and ask about the pair of
    largest preference uncertainty u_P among their ``pool_size·(pool_size−1)/2`` pairs
    (its reason for each pair: that u_P)."""

    online = False
    readings_used = frozenset()  # queries recorded episodes: never cut, no simulation

    def __init__(self, pool_size: int = 10):
        self.pool_size = pool_size

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        n = len(context.offline)
        size = min(self.pool_size, n)
        i, j = np.triu_indices(size, k=1)
        chosen = []
        for _ in range(n_pairs):
            rows = context.rng.choice(n, size=size, replace=False)
            candidates = np.stack([rows[i], rows[j]], axis=1)
            chosen.append(most_uncertain(context, context.offline, candidates, 1)[0])
        return with_uncertainty(context, pair_up(context.offline, np.stack(chosen)))
