"""The strategy contract's ask and tell: ``select`` asks, ``observe`` is told the labels of the
pairs asked, and the context is the harness's, read-only to the strategy."""

from __future__ import annotations

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import ElicitationContext, Labeller, OnlineContext, skipped
from pbrl_bench_plugins.strategies.oprl import OPRLUniform
from pbrl_bench_plugins.strategies.pbop import PbOP


class Recording(Labeller):
    """Prefers the higher return, skips every third query; keeps each batch's labels."""

    def __init__(self):
        self.given: list[np.ndarray] = []

    def label(self, pairs, returns, rng):
        labels = (returns[:, 0] > returns[:, 1]).astype(float)
        labels[2::3] = pbrl_bench.SKIP
        self.given.append(labels.copy())
        return labels


def test_a_strategy_is_told_the_labels_of_the_pairs_it_chose_after_the_context_counts_them():
    asked, told = [], []

    class Told(OPRLUniform):
        def select(self, context, n_pairs):
            asked.append(super().select(context, n_pairs))
            return asked[-1]

        def observe(self, context, pairs, labels):
            told.append((pairs, np.asarray(labels), context.n_queries, context.n_labels, len(context.skipped)))

    labeller = Recording()
    pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=9, batch_size=3),
                         plugins={"labeller": lambda: labeller, "strategy": Told})
    assert len(told) == len(asked) == len(labeller.given) == 3
    answered = 0
    for k, ((pairs, labels, n_queries, n_labels, n_skipped), chosen, given) in enumerate(
            zip(told, asked, labeller.given)):
        for side in ("first", "second"):
            np.testing.assert_array_equal(getattr(pairs, side).observations, getattr(chosen, side).observations)
        np.testing.assert_array_equal(labels, given)
        answered += int((~skipped(given)).sum())
        assert (n_queries, n_labels, n_skipped) == (3 * (k + 1), answered, k + 1)


@pytest.mark.parametrize("name", ["model", "rewards", "offline", "n_queries", "n_labels", "skipped", "rng"])
def test_the_context_is_read_only_to_the_strategy(name):
    refused = []

    class Writer(OPRLUniform):
        def select(self, context, n_pairs):
            try:
                setattr(context, name, None)
            except AttributeError:
                refused.append(name)
            return super().select(context, n_pairs)

    pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=2, batch_size=2),
                         plugins={"strategy": Writer})
    assert refused == [name]


def test_the_contexts_are_contracts_that_cannot_be_built_without_an_implementation():
    with pytest.raises(TypeError, match="abstract"):
        ElicitationContext()  # type: ignore[abstract]
    assert issubclass(OnlineContext, ElicitationContext)


def test_pbop_s_rollouts_join_the_data_when_it_is_told_the_labels():
    """PbOP's two steps meet through the contract: a batch's true-environment rollouts wait in
    the context until PbOP is told the batch's labels, and then join the data (one refit)."""
    seen = []

    class Counting(PbOP):
        def observe(self, context, pairs, labels):
            before = len(context.experience)
            super().observe(context, pairs, labels)
            seen.append((before, len(context.experience)))

    pbrl_bench.run_trial(dict(env="star-mdp", strategy="pbop", budget=6, batch_size=2),
                         plugins={"strategy": Counting})
    assert seen == [(0, 1), (1, 2), (2, 3)]
