"""Contract checks of a labeller factory, asked one-step queries of known returns."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from pbrl_bench.api.labeller import Labeller, Queries
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.testing.base import Check, constructor_rule, once, plugin_name, require, run_all


def _dummy_pairs(n: int) -> PreferencePairs:
    """``n`` pairs of one-step trajectories (state 0 -> 0); labellers judge by ``returns``."""
    batch = Trajectories(np.zeros((n, 2), np.int64), np.zeros((n, 1), np.int64),
                         np.ones(n, np.int64), "offline")
    return PreferencePairs(batch, batch)


CHECK_REFERENCES = (0.0, 10.0)
"""``(random, optimal)`` return scale of the labeller checks' queries."""


def _queries(returns: np.ndarray) -> Queries:
    """Queries of one-step pairs paying ``returns`` (N, 2) on the scale ``CHECK_REFERENCES``."""
    return Queries(_dummy_pairs(len(returns)), np.asarray(returns, float)[..., None], *CHECK_REFERENCES)


def labeller_checks(factory: Callable[..., Labeller]) -> Iterator[Check]:
    """The rules of a labeller factory (called with no arguments), asked through
    :meth:`~pbrl_bench.Labeller.answer` with one-step queries on the return scale
    ``CHECK_REFERENCES`` (random 0, optimal 10).

    ``outcomes``: ``answer(queries, rng)`` gives ``(N,)`` values in {0, 0.5, 1, NaN (skip)}.
    ``deterministic``: the same labels for the same ``rng`` seed. ``prefers-higher``:
    the higher of two returns far apart (+100 vs −100) wins in at least 90% of 200 queries.
    ``constructor``: ``factory()`` keeps its ``__init__`` parameters as same-named attributes.
    """
    name = plugin_name(factory)
    label = f"labeller {name!r}"
    n = 200
    queries = _queries(np.random.default_rng(0).normal(scale=3.0, size=(n, 2)))
    outcomes = once(lambda: [np.asarray(factory().answer(queries, np.random.default_rng(7)), dtype=float)
                              for _ in range(2)])

    def shape() -> None:
        first = outcomes()[0]
        require(first.shape == (n,), f"{label}: label() of {n} pairs has shape {first.shape}, expected ({n},)")
        require((np.isin(first, (0.0, 0.5, 1.0)) | np.isnan(first)).all(),
                 f"{label}: label() returned values outside {{0, 0.5, 1, nan}}")

    def deterministic() -> None:
        first, second = outcomes()
        require(np.array_equal(first, second, equal_nan=True),
                 f"{label}: label() is not deterministic for the same rng seed")

    def prefers_higher() -> None:
        first_better = np.random.default_rng(1).random(n) < 0.5
        far = np.where(first_better[:, None], [100.0, -100.0], [-100.0, 100.0])
        labels = np.asarray(factory().answer(_queries(far), np.random.default_rng(2)))
        agreement = float((labels == first_better).mean())
        require(agreement >= 0.9, f"{label}: preferred the higher return (+100 vs -100) in only "
                 f"{agreement:.0%} of {n} queries; expected >= 90%")

    yield Check(name, "outcomes", shape)
    yield Check(name, "deterministic", deterministic)
    yield Check(name, "prefers-higher", prefers_higher)
    yield Check(name, "constructor", lambda: constructor_rule("labeller", factory))


def check_labeller(factory: Callable[..., Labeller]) -> None:
    """Run every :func:`labeller_checks` rule."""
    run_all(labeller_checks(factory))


