"""An example third-party pbrl-bench plugin: the ``example/diverse-pairs`` strategy.

pbrl-bench finds this module through the ``pbrl_bench`` entry point declared in
``pyproject.toml`` and calls its hook implementation; nothing in pbrl-bench
imports it by name.
"""

from __future__ import annotations

import numpy as np

import pbrl_bench
from pbrl_bench import ElicitationContext, ElicitationStrategy, PreferencePairs


class DiversePairs(ElicitationStrategy):
    """Query the offline pair whose step features differ most.

    For each query, draw ``pool_size`` offline trajectories and ask about the
    pair whose summed step features (for one-hot state features: the state
    visit counts) are farthest apart in L1 distance; a pair already asked in
    this trial is never asked again while a fresh one is left in the pool.
    It is offline (``online = False``): it only reads ``context.offline``,
    ``context.features`` and ``context.rng``.
    """

    online = False

    def __init__(self, pool_size: int = 16):
        self.pool_size = pool_size
        self._asked: set[tuple[int, int]] = set()

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        offline = context.offline
        # (N, F) summed features of the decisions each trajectory took
        summed = (context.features(offline) * offline.mask[..., None]).sum(axis=1)
        size = min(self.pool_size, len(offline))
        i, j = np.triu_indices(size, k=1)
        chosen = []
        for _ in range(n_pairs):
            pool = context.rng.choice(len(offline), size=size, replace=False)
            first, second = pool[i], pool[j]
            gap = np.abs(summed[first] - summed[second]).sum(axis=1)
            asked = np.array([
                (min(a, b), max(a, b)) in self._asked
                for a, b in zip(first.tolist(), second.tolist(), strict=True)
            ])
            k = int(np.argmax(np.where(asked, -1.0, gap)))  # ties: the first in pool order
            pair = (int(first[k]), int(second[k]))
            self._asked.add((min(pair), max(pair)))
            chosen.append(pair)
        index = np.asarray(chosen)
        return PreferencePairs(offline.take(index[:, 0]), offline.take(index[:, 1]))


@pbrl_bench.hookimpl
def pbrl_bench_strategies():
    return {"example/diverse-pairs": DiversePairs}
