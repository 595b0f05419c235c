"""Richer labels (first, second, equal, skip), the skip budget rule and the B-Pref teachers."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import SKIP, BudgetExceededError, Labeller, PbrlBenchError, RewardEnsemble
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.oracle import ASK_LIMIT, Oracle
from test_oracle import STAR, pairs_of


class EveryOther(Labeller):
    """Skips queries 1, 3, 5, ... of each batch; prefers the higher return otherwise."""

    def label(self, pairs, returns, rng):
        labels = (returns[:, 0] > returns[:, 1]).astype(float)
        labels[1::2] = SKIP
        return labels


class AlwaysSkip(Labeller):
    def label(self, pairs, returns, rng):
        return np.full(len(returns), SKIP)


def test_skips_count_against_the_budget_by_default_and_are_logged():
    oracle = Oracle(STAR, EveryOther(), 5, np.random.default_rng(0))
    labels = oracle.label(pairs_of(4))
    assert labels[0] == 1 and np.isnan(labels[1]) and labels[2] == 1 and np.isnan(labels[3])
    assert oracle.n_queries == 4 and oracle.n_asked == 4 and oracle.remaining == 1
    assert [q["answer"] for q in oracle.log] == ["first", "skip", "first", "skip"]
    assert [q["label"] for q in oracle.log] == [1.0, None, 1.0, None]
    assert all(q["counted"] for q in oracle.log) and [q["n_prefs"] for q in oracle.log] == [1, 2, 3, 4]
    with pytest.raises(BudgetExceededError, match="query 6 exceeds the budget of 5"):
        oracle.label(pairs_of(2))


def test_skips_may_be_free():
    oracle = Oracle(STAR, EveryOther(), 3, np.random.default_rng(0), count_skips=False)
    oracle.label(pairs_of(2))
    oracle.label(pairs_of(2), round_index=1)
    assert oracle.n_queries == 2 and oracle.n_asked == 4 and oracle.remaining == 1
    assert [q["counted"] for q in oracle.log] == [True, False, True, False]
    assert [q["query"] for q in oracle.log] == [1, 2, 3, 4] and [q["n_prefs"] for q in oracle.log] == [1, 1, 2, 2]
    with pytest.raises(BudgetExceededError, match="query 4 exceeds the budget of 3"):
        oracle.label(pairs_of(2))  # both could be answered: refused whole
    oracle.label(pairs_of(1))
    assert oracle.n_queries == 3 and oracle.remaining == 0


def test_free_skips_stop_at_the_ask_limit():
    oracle = Oracle(STAR, AlwaysSkip(), 2, np.random.default_rng(0), count_skips=False)
    for _ in range(ASK_LIMIT):
        oracle.label(pairs_of(2))
    assert oracle.n_queries == 0 and oracle.n_asked == 2 * ASK_LIMIT and oracle.remaining == 0
    with pytest.raises(BudgetExceededError, match=f"limit of {2 * ASK_LIMIT} queries asked"):
        oracle.label(pairs_of(1))


def test_count_skips_must_be_a_bool():
    with pytest.raises(PbrlBenchError, match="count_skips must be true or false, got 'yes'"):
        TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, count_skips="yes")
    assert TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, count_skips=False).count_skips is False


def test_a_trial_of_skips_keeps_its_prior_reward_and_logs_every_skip(tmp_path):
    curve = pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=6, batch_size=3),
                                 trial_dir=tmp_path, plugins={"labeller": AlwaysSkip})
    assert curve["n_prefs"].tolist() == [0, 3, 6]
    assert curve["score"].nunique() == 1  # no label: the reward model (and so the policy) never changed
    log = [json.loads(line) for line in (tmp_path / "queries.jsonl").read_text().splitlines()]
    assert [q["answer"] for q in log] == ["skip"] * 6 and all(q["label"] is None for q in log)


def test_free_skips_end_the_trial_at_the_ask_limit():
    curve = pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=1, count_skips=False),
                                 plugins={"labeller": AlwaysSkip})
    assert curve["n_prefs"].tolist() == [0] * (ASK_LIMIT + 1)  # one query per round, none counted


def test_the_reward_fit_gets_only_the_answered_pairs(tmp_path, monkeypatch):
    fits: list[tuple[int, np.ndarray]] = []
    fit = RewardEnsemble.fit

    def recording(self, first, first_mask, second, second_mask, labels, rng):
        fits.append((len(first), np.array(labels)))
        return fit(self, first, first_mask, second, second_mask, labels, rng)

    monkeypatch.setattr(RewardEnsemble, "fit", recording)
    pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=8, batch_size=4),
                         trial_dir=tmp_path, plugins={"labeller": EveryOther})
    log = [json.loads(line) for line in (tmp_path / "queries.jsonl").read_text().splitlines()]
    answered = [q["label"] for q in log if q["answer"] != "skip"]
    assert len(log) == 8 and len(answered) == 4
    assert [n for n, _ in fits] == [2, 4]  # each round's two answers, appended
    assert fits[-1][1].tolist() == answered


def test_equal_labels_pull_the_two_returns_together():
    """Two one-step trajectories with one-hot features: 40 'equal' labels give them nearly equal
    returns, 40 'first' labels separate them."""
    a, b = np.array([[[1.0, 0.0]]] * 40), np.array([[[0.0, 1.0]]] * 40)
    mask = np.ones((40, 1), bool)

    def gap(label: float) -> float:
        rewards = RewardEnsemble(2, kind="linear", seed=0, anchor=0.01)
        rewards.fit(a, mask, b, mask, np.full(40, label), np.random.default_rng(0))
        return float(np.abs(rewards.returns(a[:1], mask[:1]) - rewards.returns(b[:1], mask[:1])).mean())

    assert gap(0.5) < 0.1 < 2.0 < gap(1.0)


class AnswersOnce(Labeller):
    """Answers its first batch, skips every later one."""

    def __init__(self):
        self.calls = 0

    def label(self, pairs, returns, rng):
        self.calls += 1
        labels = (returns[:, 0] > returns[:, 1]).astype(float)
        return labels if self.calls == 1 else np.full(len(returns), SKIP)


def test_a_round_of_skips_does_not_refit(monkeypatch):
    fits: list[int] = []
    fit = RewardEnsemble.fit

    def recording(self, first, *args):
        fits.append(len(first))
        return fit(self, first, *args)

    monkeypatch.setattr(RewardEnsemble, "fit", recording)
    curve = pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=9, batch_size=3),
                                 plugins={"labeller": AnswersOnce})
    assert fits == [3] and curve["n_prefs"].tolist() == [0, 3, 6, 9]
    assert curve["score"].iloc[1:].nunique() == 1  # the rounds of skips leave the first round's reward
