"""The oracle: the only path from a query to a label, counting and capping queries."""

from __future__ import annotations

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import BudgetExceededError, Labeller, PbrlBenchError, PreferencePairs
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.oracle import Oracle

STAR = pbrl_bench.environments()["star-mdp"]


class Spy(Labeller):
    """The deterministic rule, recording what it is asked."""

    def __init__(self):
        self.calls: list[np.ndarray] = []

    def label(self, pairs, returns, rng):
        self.calls.append(np.array(returns))
        return (returns[:, 0] > returns[:, 1]).astype(int)


def star_batch(paths: list[list[int]], source: str = "offline") -> Trajectories:
    """Star MDP trajectories visiting ``paths`` (each 5 states, 4 decisions of action 0)."""
    obs = np.asarray(paths)
    return Trajectories(obs, np.zeros((len(paths), 4), np.int64), np.full(len(paths), 4), source)


# returns: s2 pays 6, s4 pays 10, s3 pays -1 (each decision is taken in the state it pays)
GOOD = [0, 1, 2, 2, 2]  # 0 + 0 + 6 + 6 = 12
BAD = [0, 1, 3, 3, 3]  # 0 + 0 - 1 - 1 = -2


def pairs_of(n: int, first_source="offline", second_source="offline") -> PreferencePairs:
    first, second = star_batch([GOOD] * n, first_source), star_batch([BAD] * n, second_source)
    return PreferencePairs(first, second)


def make_oracle(budget: int) -> tuple[Oracle, Spy]:
    spy = Spy()
    return Oracle(STAR, spy, budget, np.random.default_rng(0)), spy


def test_counts_labels_and_true_returns():
    oracle, spy = make_oracle(5)
    labels = oracle.label(pairs_of(3))
    np.testing.assert_array_equal(labels, [1, 1, 1])
    assert oracle.n_queries == 3 and oracle.remaining == 2
    np.testing.assert_allclose(spy.calls[0], [[12.0, -2.0]] * 3)
    labels = oracle.label(PreferencePairs(star_batch([BAD]), star_batch([GOOD])), round_index=1)
    np.testing.assert_array_equal(labels, [0])
    assert oracle.n_queries == 4
    assert [q["query"] for q in oracle.log] == [1, 2, 3, 4]
    assert [q["round"] for q in oracle.log] == [0, 0, 0, 1]
    assert oracle.log[0]["first_return"] == 12.0 and oracle.log[0]["second_return"] == -2.0
    assert oracle.log[3]["label"] == 0


def test_refuses_the_query_past_the_budget_and_labels_nothing():
    oracle, spy = make_oracle(4)
    oracle.label(pairs_of(4))
    assert oracle.remaining == 0
    with pytest.raises(BudgetExceededError, match="query 5 exceeds the budget of 4"):
        oracle.label(pairs_of(1))
    assert oracle.n_queries == 4 and len(oracle.log) == 4 and len(spy.calls) == 1


def test_a_batch_overshooting_the_budget_is_refused_whole():
    oracle, spy = make_oracle(5)
    oracle.label(pairs_of(3))
    with pytest.raises(BudgetExceededError):
        oracle.label(pairs_of(3))  # 6 > 5: nothing of the batch is labelled
    assert oracle.n_queries == 3 and len(oracle.log) == 3 and len(spy.calls) == 1
    oracle.label(pairs_of(2))  # exactly the rest is fine
    assert oracle.n_queries == 5 and oracle.remaining == 0
    with pytest.raises(BudgetExceededError):
        oracle.label(pairs_of(1))
    assert oracle.n_queries == 5


def test_logs_provenance_and_the_trajectories():
    oracle, _ = make_oracle(10)
    oracle.label(pairs_of(2, "simulated", "offline"))
    oracle.label(pairs_of(1, "rollout", "simulated"))
    sources = [(q["first_source"], q["second_source"]) for q in oracle.log]
    assert sources == [("simulated", "offline")] * 2 + [("rollout", "simulated")]
    assert oracle.log[0]["first"] == {"observations": GOOD, "actions": [0, 0, 0, 0],
                                      "described": [str(s) for s in GOOD]}
    assert oracle.log[0]["second"]["observations"] == BAD


def test_short_trajectories_pay_only_their_decisions():
    oracle, spy = make_oracle(2)
    short = Trajectories(np.asarray([GOOD]), np.zeros((1, 4), np.int64), np.asarray([2]), "offline")
    oracle.label(PreferencePairs(short, star_batch([BAD])))
    np.testing.assert_allclose(spy.calls[0], [[0.0, -2.0]])  # s0, s1 only
    assert oracle.log[0]["first"]["observations"] == GOOD[:3]


class Broken(Labeller):
    def label(self, pairs, returns, rng):
        return np.full(len(returns), 2)


def test_a_labeller_answering_outside_0_1_is_refused_and_not_counted():
    oracle = Oracle(STAR, Broken(), 5, np.random.default_rng(0))
    with pytest.raises(PbrlBenchError, match="outside"):
        oracle.label(pairs_of(2))
    assert oracle.n_queries == 0 and oracle.log == []


def test_trial_n_prefs_is_the_oracle_count(tmp_path):
    curve = pbrl_bench.run_trial(
        dict(env="star-mdp", strategy="oprl-uniform", budget=7, batch_size=3), trial_dir=tmp_path
    )
    assert curve["n_prefs"].tolist() == [0, 3, 6, 7]
    lines = (tmp_path / "queries.jsonl").read_text().splitlines()
    assert len(lines) == 7
