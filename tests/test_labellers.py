"""Richer labels (first, second, equal, skip), the skip budget rule and the B-Pref teachers."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from test_oracle import STAR, pairs_of

import pbrl_bench
from pbrl_bench import SKIP, BudgetExceededError, Labeller, PbrlBenchError, PreferencePairs, RewardEnsemble
from pbrl_bench.experiment.config import TrialConfig, file_name
from pbrl_bench.experiment.oracle import ASK_LIMIT, Oracle
from pbrl_bench_plugins.strategies.oprl import OPRLUniform
from pbrl_bench_plugins.strategies.pairing import content_key, drop_skipped, most_uncertain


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



def test_a_strategy_never_sees_a_skip_as_an_answer():
    """What the strategy sees before each batch: N_p counts the skips (count_skips), the answers
    and the reward ensemble's data do not, and the skipped pairs are handed back as skipped."""
    from pbrl_bench_plugins.strategies.oprl import OPRLUniform

    seen: list[tuple[int, int, int, int]] = []
    asked: list[pbrl_bench.PreferencePairs] = []

    class Spy(OPRLUniform):
        def select(self, context, n_pairs):
            seen.append((context.n_queries, context.n_labels, context.rewards.n_seen, len(context.skipped)))
            for earlier, batch in zip(asked, context.skipped):  # EveryOther skips the second of each 3
                assert np.array_equal(batch.first.observations, earlier.first.observations[1:2])
                assert np.array_equal(batch.second.observations, earlier.second.observations[1:2])
            asked.append(super().select(context, n_pairs))
            return asked[-1]

    pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=9, batch_size=3),
                         plugins={"labeller": EveryOther, "strategy": Spy})
    assert seen == [(0, 0, 0, 0), (3, 2, 2, 1), (6, 4, 4, 2)]


class SkipsAfterFirst(Labeller):
    """Answers the first batch, skips every later one, and records the contents of every pair asked
    after the first batch."""

    def __init__(self):
        self.calls = 0
        self.later: list[frozenset[bytes]] = []

    def label(self, pairs, returns, rng):
        self.calls += 1
        if self.calls == 1:
            return (returns[:, 0] > returns[:, 1]).astype(float)
        self.later += [frozenset((content_key(pairs.first, k), content_key(pairs.second, k)))
                       for k in range(len(pairs))]
        return np.full(len(returns), SKIP)


def test_the_most_uncertain_pairs_leave_out_skipped_ones():
    """Four distinct trajectories; one reward member predicts returns 0, 1, 2, 3 and the other 0
    everywhere, so u_P grows with the gap of the first member's returns. The skipped pairs, in
    either order, are not chosen again while another candidate is left; when every candidate was
    skipped, all of them are offered again."""
    pool = pairs_of(4).first
    pool.observations[:, 0] = np.arange(4)
    candidates = np.array([(i, j) for i in range(4) for j in range(i + 1, 4)])
    context = SimpleNamespace(skipped=[], predicted_returns=lambda trajectories: np.stack(
        [trajectories.observations[:, 0], np.zeros(len(trajectories))]).astype(float))
    chosen = most_uncertain(context, pool, candidates, 3)
    assert [tuple(map(int, pair)) for pair in chosen] == [(0, 3), (0, 2), (1, 3)]
    context.skipped = [PreferencePairs(pool.take(np.array([3, 1])), pool.take(np.array([0, 3])))]
    chosen = most_uncertain(context, pool, candidates, 3)
    assert [tuple(map(int, pair)) for pair in chosen] == [(0, 2), (0, 1), (1, 2)]
    context.skipped.append(PreferencePairs(pool.take(np.array([0, 0, 1, 2])), pool.take(np.array([2, 1, 2, 3]))))
    np.testing.assert_array_equal(drop_skipped(context, pool, candidates), candidates)


def test_a_trial_whose_labeller_skips_spends_its_budget_on_skips():
    """Sim-OPRL on Gridworld under a labeller that skips every batch after the first: the skips
    count against the budget (B-Pref's default), so 20 of the 24 queries are skips."""
    labeller = SkipsAfterFirst()
    curve = pbrl_bench.run_trial(dict(env="gridworld", strategy="sim-oprl", budget=24, batch_size=4),
                                 plugins={"labeller": lambda: labeller})
    assert len(labeller.later) == 20 and labeller.calls == 6 and curve["n_prefs"].max() == 24


def test_oprl_uniform_redraws_a_skipped_pair():
    """Three distinct offline trajectories, two of their three pairs skipped: every draw is the third."""
    offline = pairs_of(3).first
    offline.observations[:, 0] = np.arange(3)
    skipped = PreferencePairs(offline.take(np.array([0, 2])), offline.take(np.array([1, 1])))
    context = SimpleNamespace(offline=offline, rng=np.random.default_rng(0), skipped=[skipped])
    pairs = OPRLUniform().select(context, 20)
    assert all({int(pairs.first.observations[k, 0]), int(pairs.second.observations[k, 0])} == {0, 2}
               for k in range(20))


def test_the_reward_ensemble_refuses_a_skip_as_a_label():
    one = np.ones((2, 1, 2))
    mask = np.ones((2, 1), bool)
    with pytest.raises(ValueError, match="skipped queries .* must be left out"):
        RewardEnsemble(2, kind="linear", seed=0).fit(one, mask, one, mask, np.array([1.0, SKIP]),
                                                     np.random.default_rng(0))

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


# --------------------------------------------------------------------------- B-Pref teachers

LABELLERS = pbrl_bench.labellers()
BPREF = LABELLERS["bpref"]


def queries(step_rewards, random_return: float = 0.0, optimal_return: float = 10.0) -> pbrl_bench.Queries:
    """Queries paying ``step_rewards`` (N, 2, H) on the return scale [random, optimal]."""
    steps = np.asarray(step_rewards, float)
    n, horizon = steps.shape[0], steps.shape[-1]
    batch = pbrl_bench.Trajectories(np.zeros((n, horizon + 1), np.int64), np.zeros((n, horizon), np.int64),
                                    np.full(n, horizon), "offline")
    return pbrl_bench.Queries(pbrl_bench.PreferencePairs(batch, batch), steps, random_return, optimal_return)


def one_step(returns) -> pbrl_bench.Queries:
    return queries(np.asarray(returns, float)[:, :, None])


def within_binomial(hits: np.ndarray, p: float) -> bool:
    """The frequency of ``hits`` is within 4 binomial standard errors of ``p``."""
    return abs(hits.mean() - p) <= 4 * np.sqrt(p * (1 - p) / len(hits))


RANDOM_RETURNS = np.round(np.random.default_rng(3).normal(scale=3, size=(300, 2))).clip(-4, 4)  # many ties


def test_beta_infinity_is_the_deterministic_labeller():
    q = one_step(RANDOM_RETURNS)
    expected = LABELLERS["deterministic"]().label(q.pairs, q.returns, np.random.default_rng(0))
    assert (expected == 0.5).sum() > 20  # the case has ties
    for teacher in (BPREF(), LABELLERS["teacher/oracle"](), BPREF(beta="inf")):
        np.testing.assert_array_equal(teacher.answer(q, np.random.default_rng(1)), expected)


def test_mistake_one_flips_every_deterministic_label():
    q = one_step(RANDOM_RETURNS)
    exact = BPREF().answer(q, np.random.default_rng(0))
    flipped = BPREF(mistake=1.0).answer(q, np.random.default_rng(0))
    np.testing.assert_array_equal(flipped, 1 - exact)  # ties (0.5) stay 0.5


def test_mistake_rate_is_epsilon():
    q = one_step(np.tile([[2.0, 1.0]], (20000, 1)))
    wrong = LABELLERS["teacher/mistake"]().answer(q, np.random.default_rng(5)) == 0
    assert within_binomial(wrong, 0.1) and not within_binomial(wrong, 0.08)


@pytest.mark.parametrize("beta, units, difference, p", [
    (1.0, "return", 1.0, 1 / (1 + np.exp(-1.0))),      # σ(1) = 0.731
    (1.0, "return", -2.0, 1 / (1 + np.exp(2.0))),      # σ(-2) = 0.119
    (10.0, "range", 1.0, 1 / (1 + np.exp(-1.0))),      # σ(10 · 1 / 10): the range is 10
    (0.5, "range", 4.0, 1 / (1 + np.exp(-0.2))),       # σ(0.5 · 4 / 10) = 0.550
])
def test_beta_samples_bradley_terry(beta, units, difference, p):
    q = one_step(np.tile([[difference, 0.0]], (20000, 1)))
    first = BPREF(beta=beta, beta_units=units).answer(q, np.random.default_rng(11)) == 1
    assert within_binomial(first, p)


def test_the_noisy_preset_is_beta_one_per_unit_of_return():
    q = one_step(np.tile([[1.0, 0.0]], (20000, 1)))
    first = LABELLERS["teacher/noisy"]().answer(q, np.random.default_rng(2)) == 1
    assert within_binomial(first, 1 / (1 + np.exp(-1.0)))


def test_skip_exactly_when_both_returns_are_at_most_the_threshold():
    # scale [-2, 8]: δ_skip = 0.1 is a return of -2 + 0.1 · 10 = -1
    returns = np.array([[-1.0, -1.0], [-1.0, -5.0], [-0.999, -5.0], [-5.0, -0.999], [3.0, 4.0]])
    q = queries(returns[:, :, None], random_return=-2.0, optimal_return=8.0)
    labels = LABELLERS["teacher/skip"]().answer(q, np.random.default_rng(0))
    assert np.isnan(labels).tolist() == [True, True, False, False, False]
    assert labels[2:].tolist() == [1.0, 0.0, 0.0]
    assert not np.isnan(BPREF().answer(q, np.random.default_rng(0))).any()  # skip=None never skips


def test_equal_exactly_when_the_returns_are_closer_than_the_threshold():
    # range 10: δ_equal = 0.1 is a return difference of 1
    q = one_step(np.array([[3.0, 2.01], [3.0, 2.0], [2.0, 2.99], [-4.0, 4.0]]))
    labels = LABELLERS["teacher/equal"]().answer(q, np.random.default_rng(0))
    assert labels.tolist() == [0.5, 1.0, 0.5, 0.0]
    assert BPREF(equal=0.1, mistake=1.0).answer(q, np.random.default_rng(0)).tolist() == [0.5, 0.0, 0.5, 1.0]


def test_myopia_weighs_step_t_by_gamma_to_the_steps_left():
    """H = 3: first pays 1 at t = 0 (weight 0.9² = 0.81), second 0.9 at t = 2 (weight 1): the
    rational teacher prefers the first (1 > 0.9), the myopic one the second (0.81 < 0.9)."""
    steps = np.array([[[1.0, 0.0, 0.0], [0.0, 0.0, 0.9]]])
    assert BPREF().answer(queries(steps), np.random.default_rng(0)).tolist() == [1.0]
    assert LABELLERS["teacher/myopic"]().answer(queries(steps), np.random.default_rng(0)).tolist() == [0.0]
    many = queries(np.tile(steps, (20000, 1, 1)))
    first = BPREF(beta=10.0, gamma=0.9).answer(many, np.random.default_rng(4)) == 1
    assert within_binomial(first, 1 / (1 + np.exp(-10.0 * (0.81 - 0.9))))


def test_presets_change_one_knob_each():
    neutral = {"beta": np.inf, "gamma": 1.0, "mistake": 0.0, "skip": None, "equal": 0.0}
    changed = {"teacher/oracle": {}, "teacher/noisy": {"beta": 1.0}, "teacher/mistake": {"mistake": 0.1},
               "teacher/skip": {"skip": 0.1}, "teacher/myopic": {"gamma": 0.9}, "teacher/equal": {"equal": 0.1}}
    for name, knobs in changed.items():
        teacher = LABELLERS[name]()
        assert {k: getattr(teacher, k) for k in neutral} == {**neutral, **knobs}, name
    assert LABELLERS["teacher/noisy"](beta=2.0, beta_units="range").beta == 2.0  # presets take parameters


@pytest.mark.parametrize("params, message", [
    ({"beta": -1}, "bpref beta must be a positive number or inf, got -1"),
    ({"beta": "high"}, "bpref beta must be a positive number or inf, got 'high'"),
    ({"gamma": 0.0}, "bpref gamma must be in (0, 1], got 0.0"),
    ({"mistake": 1.5}, "bpref mistake must be a probability in [0, 1], got 1.5"),
    ({"equal": -0.1}, "bpref equal must be a non-negative fraction of the return range, got -0.1"),
    ({"beta_units": "nats"}, "bpref beta_units must be one of return, range, got 'nats'"),
])
def test_bad_bpref_parameters_are_one_line(params, message):
    with pytest.raises(PbrlBenchError) as info:
        BPREF(**params)
    assert str(info.value) == message


def test_a_teacher_name_with_a_slash_runs_a_trial(tmp_path):
    config = TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=8, labeller="teacher/skip")
    assert f"_oprl-uniform_{file_name('teacher/skip')}_seed0_" in config.trial_id and "/" not in config.trial_id
    curve = pbrl_bench.run_trial(config, trial_dir=tmp_path / config.trial_id)
    assert set(curve["labeller"]) == {"teacher/skip"} and curve["n_prefs"].iloc[-1] == 8
    log = [json.loads(line) for line in (tmp_path / config.trial_id / "queries.jsonl").read_text().splitlines()]
    assert len(log) == 8 and {q["answer"] for q in log} <= {"first", "second", "equal", "skip"}


def test_the_cli_labeller_override_takes_a_teacher():
    from pbrl_bench.experiment.suite import expand, get_suite

    trials = expand(get_suite("smoke"), labeller="teacher/myopic", seeds=1)
    assert trials and {t.labeller for t in trials} == {"teacher/myopic"}
    assert all(file_name("teacher/myopic") in t.trial_id for t in trials)


# --------------------------------------------------------------------------- suites of teachers


def test_the_teachers_suite_runs_every_strategy_under_every_preset_with_references_once():
    from pbrl_bench.experiment.suite import expand, get_suite

    trials = expand(get_suite("teachers"))
    refs = [t for t in trials if t.kind == "references"]
    runs = [t for t in trials if t.kind == "elicitation"]
    seeds = get_suite("teachers").seeds
    assert len(refs) == 2 * seeds and {t.labeller for t in refs} == {None}
    assert {t.labeller for t in runs} == {name for name in LABELLERS if name.startswith("teacher/")}
    assert len(runs) == 2 * 4 * 6 * seeds and len({t.trial_id for t in trials}) == len(trials)
    single = expand(get_suite("teachers"), labeller="teacher/noisy")
    assert {t.labeller for t in single if t.kind == "elicitation"} == {"teacher/noisy"}
    assert len(single) == 2 * seeds + 2 * 4 * seeds


@pytest.mark.parametrize("extra, message", [
    ("labeller: deterministic\nlabellers: [teacher/noisy]\n", "set labeller or labellers, not both"),
    ("labellers: teacher/noisy\n", "labellers: expected a non-empty list of labeller names"),
    ("labellers: []\n", "labellers: expected a non-empty list of labeller names"),
])
def test_bad_labellers_in_a_suite_are_one_line(tmp_path, extra, message):
    from pbrl_bench import SuiteError
    from pbrl_bench.experiment.suite import load_suite

    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nstrategies: [oprl-uniform]\n" + extra
                    + "experiments:\n  - env: star-mdp\n    budget: 4\n")
    with pytest.raises(SuiteError, match=message.replace("[", r"\[")):
        load_suite(path)


def test_an_unknown_teacher_in_a_suite_names_the_close_match(tmp_path):
    from pbrl_bench import UnknownNameError
    from pbrl_bench.experiment.suite import expand, load_suite

    path = tmp_path / "typo.yaml"
    path.write_text("name: typo\nstrategies: [oprl-uniform]\nlabellers: [teacher/oracle, teacher/misstake]\n"
                    "experiments:\n  - env: star-mdp\n    budget: 4\n")
    with pytest.raises(UnknownNameError, match="teacher/misstake.*did you mean: teacher/mistake"):
        expand(load_suite(path))



# --------------------------------------------------------------------------- the strategy's reasons

def test_the_strategy_s_reason_for_each_pair_is_logged(tmp_path):
    config = dict(env="star-mdp", strategy="oprl-uncertainty", budget=4, batch_size=2)
    pbrl_bench.run_trial(config, trial_dir=tmp_path / "u")
    pbrl_bench.run_trial({**config, "strategy": "oprl-uniform"}, trial_dir=tmp_path / "uniform")
    pbrl_bench.run_trial({**config, "strategy": "sim-oprl"}, trial_dir=tmp_path / "sim")
    logs = {name: [json.loads(line) for line in (tmp_path / name / "queries.jsonl").read_text().splitlines()]
            for name in ("u", "uniform", "sim")}
    assert [sorted(q["reasons"]) for q in logs["u"] + logs["sim"]] == [["u_P"]] * 8
    u = [q["reasons"]["u_P"] for q in logs["u"]]
    assert all(0 <= v <= 1 for v in u) and len(set(u)) > 1
    assert [q["reasons"] for q in logs["uniform"]] == [{}] * 4  # picked at random: no reason


def test_reasons_follow_their_pairs():
    pairs = pairs_of(3)
    scored = pbrl_bench.PreferencePairs(pairs.first, pairs.second, {"u_P": np.array([0.1, 0.2, 0.3])})
    assert scored.take(np.array([2, 0])).reasons["u_P"].tolist() == [0.3, 0.1]
    with pytest.raises(ValueError, match=r"reason 'u_P' needs one score per pair, \(3,\); got shape \(2,\)"):
        pbrl_bench.PreferencePairs(pairs.first, pairs.second, {"u_P": np.array([0.1, 0.2])})
