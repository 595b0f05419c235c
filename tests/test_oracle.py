"""The oracle: the only path from a query to a label, counting and capping queries."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import BudgetExceededError, Labeller, PbrlBenchError, PreferencePairs
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.oracle import Oracle
from pbrl_bench.trial.loop import eval_chunks

STAR = pbrl_bench.environments()["star-mdp"]


class Spy(Labeller):
    """The deterministic rule, recording what it is asked."""

    def __init__(self):
        self.calls: list[np.ndarray] = []

    def label(self, pairs, returns, rng):
        self.calls.append(np.array(returns))
        return (returns[:, 0] > returns[:, 1]).astype(int)


# returns: s2 pays 6, s4 pays 10, s3 pays -1, on entering them (the default reward reading)
GOOD = [0, 1, 2, 2, 2]  # 0 + 6 + 6 + 6 = 18, actions 0 0 0 0
BAD = [0, 1, 3, 3, 3]  # 0 - 1 - 1 - 1 = -3, actions 0 3 0 0 (a3 moves s1 to s3)
ACTIONS = {tuple(GOOD): [0, 0, 0, 0], tuple(BAD): [0, 3, 0, 0]}


def star_batch(paths: list[list[int]], source: str = "offline") -> Trajectories:
    """Star MDP trajectories visiting ``paths`` (each 5 states, 4 decisions), by feasible actions."""
    obs = np.asarray(paths)
    actions = np.asarray([ACTIONS.get(tuple(p), [0, 0, 0, 0]) for p in paths])
    return Trajectories(obs, actions, np.full(len(paths), 4), source)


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
    np.testing.assert_allclose(spy.calls[0], [[18.0, -3.0]] * 3)
    labels = oracle.label(PreferencePairs(star_batch([BAD]), star_batch([GOOD])), round_index=1)
    np.testing.assert_array_equal(labels, [0])
    assert oracle.n_queries == 4
    assert [q["query"] for q in oracle.log] == [1, 2, 3, 4]
    assert [q["round"] for q in oracle.log] == [0, 0, 0, 1]
    assert oracle.log[0]["first_return"] == 18.0 and oracle.log[0]["second_return"] == -3.0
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
    np.testing.assert_allclose(spy.calls[0], [[6.0, -3.0]])  # entering s1 and s2 only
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


def test_eval_pairs_checkpoints_inside_a_batch_with_the_same_queries(tmp_path):
    """``eval_pairs`` evaluates between the pairs of a batch; the strategy's batches, its reward
    fits, and so the queries asked and the scores at the batch ends, are those of the per-batch
    run (Sim-OPRL's queries depend on the reward ensemble)."""
    base = dict(env="star-mdp", strategy="sim-oprl", budget=7, batch_size=3)
    fine = pbrl_bench.run_trial({**base, "eval_pairs": 2}, trial_dir=tmp_path / "fine")
    batch = pbrl_bench.run_trial(base, trial_dir=tmp_path / "batch")
    assert fine["n_prefs"].tolist() == [0, 2, 4, 6, 7]
    assert batch["n_prefs"].tolist() == [0, 3, 6, 7]
    shared = fine.set_index("n_prefs").loc[[0, 6, 7], "value"]
    np.testing.assert_array_equal(shared, batch.set_index("n_prefs").loc[[0, 6, 7], "value"])
    asked = [[json.loads(line)[k] for k in ("first", "second")]
             for line in (tmp_path / "fine" / "queries.jsonl").read_text().splitlines()]
    per_batch = [[json.loads(line)[k] for k in ("first", "second")]
                 for line in (tmp_path / "batch" / "queries.jsonl").read_text().splitlines()]
    assert asked == per_batch


def test_eval_chunks_cut_where_the_count_crosses_a_multiple():
    chunks = eval_chunks(done=96, n_pairs=100, every=25)
    assert [len(c) for c in chunks] == [4, 25, 25, 25, 21]
    assert np.concatenate(chunks).tolist() == list(range(100))
    assert [len(c) for c in eval_chunks(0, 4, 4)] == [4]


def test_eval_every_and_eval_pairs_are_exclusive():
    with pytest.raises(PbrlBenchError, match="not both"):
        TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, eval_every=2, eval_pairs=1)
    with pytest.raises(PbrlBenchError, match="termination must be one of end, absorb, got 'loop'"):
        TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, termination="loop")


def test_a_trajectory_is_scored_as_generated_and_its_infeasible_step_logged():
    """s1 --a0--> s3 is impossible in the Star MDP (a0 leads to s2 or stays): by default the
    oracle scores the trajectory as generated (the -1s are paid) and logs the impossible step;
    under ``oracle_cut: feasible`` it is scored up to that step only, and the log says why."""
    impossible = Trajectories(np.array([[0, 1, 3, 3, 3]]), np.zeros((1, 4), np.int64), np.array([4]), "simulated")
    oracle, spy = make_oracle(4)
    oracle.label(PreferencePairs(impossible, star_batch([GOOD])))
    assert spy.calls[-1][0, 0] == -3.0
    entry = oracle.log[-1]
    assert entry["first_scored_decisions"] == 4 and entry["first_cut"] is None
    assert entry["first_infeasible"] == 2 and entry["second_infeasible"] is None
    assert oracle.scored(PreferencePairs(impossible, impossible)).first.lengths.tolist() == [4]

    spy = Spy()
    cutting = Oracle(STAR, spy, 4, np.random.default_rng(0), cut="feasible")
    cutting.label(PreferencePairs(impossible, star_batch([GOOD])))
    assert spy.calls[-1][0, 0] == 0.0  # entering s1 pays nothing; the -1s after the jump are not paid
    entry = cutting.log[-1]
    assert entry["first_scored_decisions"] == 1 and entry["first_cut"] == "infeasible decision 2"
    assert entry["second_cut"] is None and entry["second_scored_decisions"] == 4
    assert cutting.scored(PreferencePairs(impossible, impossible)).first.lengths.tolist() == [1]
    with pytest.raises(PbrlBenchError, match="oracle_cut must be one of true-end, feasible"):
        Oracle(STAR, spy, 4, np.random.default_rng(0), cut="none")


def test_the_oracle_cut_is_a_reading_of_the_trial(tmp_path):
    """``readings: {oracle_cut: feasible}`` reaches the oracle; the curve names the readings."""
    base = dict(env="star-mdp", strategy="sim-oprl", budget=4, batch_size=4, seed=1)
    cut = pbrl_bench.run_trial({**base, "readings": {"oracle_cut": "feasible"}}, trial_dir=tmp_path / "cut")
    whole = pbrl_bench.run_trial(base, trial_dir=tmp_path / "whole")
    others = "reward=state-entered, selection=per-query, u_T_unseen=max"
    assert set(cut["readings"]) == {f"horizon=H+1, oracle_cut=feasible, {others}"}
    assert set(whole["readings"]) == {f"horizon=H+1, oracle_cut=true-end, {others}"}
    logged = [json.loads(line) for line in (tmp_path / "whole" / "queries.jsonl").read_text().splitlines()]
    assert all(q["first_cut"] is None or q["first_cut"].startswith("true end") for q in logged)
    with pytest.raises(PbrlBenchError, match="unknown reading 'cut' for environment 'star-mdp'; readings: "
                                             "horizon, oracle_cut, reward, selection, u_T_unseen"):
        pbrl_bench.run_trial({**base, "readings": {"cut": "feasible"}})


MINIGRID = pbrl_bench.environments()["minigrid-fourrooms"]


def test_a_simulated_trajectory_through_the_goal_pays_at_most_one_real_return():
    """A model rollout that reaches the MiniGrid goal and stays on it is cut at the goal, its
    first true end: the oracle pays at most what one real trajectory can earn (< 1), never the
    goal reward per step, under either ``oracle_cut`` reading."""
    goal = (3, 1)
    path = [(1, 1, 0), (2, 1, 0), (3, 1, 0)] + [(3, 1, 0)] * 8  # east, east onto the goal, then sit
    obs = np.array([[x, y, d, *goal] for x, y, d in path])[None]
    actions = np.full((1, len(path) - 1), 2)  # forward: into the wall beyond the goal
    sitting = Trajectories(obs, actions, np.array([len(path) - 1]), "simulated")
    oracle = Oracle(MINIGRID, Spy(), 2, np.random.default_rng(0))
    oracle.label(PreferencePairs(sitting, sitting))
    paid = oracle.log[-1]["first_return"]
    assert paid == pytest.approx(1 - 0.9 * 2 / 100) and paid < 1.0
    assert oracle.log[-1]["first_cut"] == "true end after decision 2"
    # absorbing termination: the trajectory cut at its true end continues on the goal to the horizon
    # for the reward fit, while one cut before an impossible step keeps only its possible prefix
    absorbed = oracle.scored(PreferencePairs(sitting, sitting), absorbing=True).first
    assert absorbed.lengths.tolist() == [sitting.horizon]
    assert (absorbed.observations[0, 3:] == absorbed.observations[0, 2]).all()
    for cut in ("true-end", "feasible"):
        paying = Oracle(MINIGRID, Spy(), 2, np.random.default_rng(0), cut=cut)
        paying.label(PreferencePairs(sitting, sitting))
        assert paying.log[-1]["first_return"] < 1.0
    impossible = Trajectories(np.array([[0, 1, 3, 3, 3]]), np.zeros((1, 4), np.int64), np.array([4]), "simulated")
    kept = Oracle(STAR, Spy(), 2, np.random.default_rng(0), cut="feasible").scored(
        PreferencePairs(impossible, impossible), True)
    assert kept.first.lengths.tolist() == [1]


def test_labellers_call_exact_ties_equal():
    labellers = pbrl_bench.labellers()
    returns = np.array([[1.0, 1.0], [2.0, 0.0], [0.0, 2.0]])
    pairs = pairs_of(3)
    assert labellers["deterministic"]().label(pairs, returns, np.random.default_rng(0)).tolist() == [0.5, 1, 0]
    soft = labellers["bradley-terry"](beta=100.0, ties="equal").label(pairs, returns, np.random.default_rng(0))
    assert soft.tolist() == [0.5, 1, 0]
    with pytest.raises(PbrlBenchError, match="ties must be one of sample, equal"):
        labellers["deterministic"](ties="never")


def test_the_oracle_accepts_soft_labels_and_rejects_others():
    class Half(Labeller):
        def label(self, pairs, returns, rng):
            return np.full(len(returns), 0.5)

    class Third(Labeller):
        def label(self, pairs, returns, rng):
            return np.full(len(returns), 1 / 3)

    assert Oracle(STAR, Half(), 4, np.random.default_rng(0)).label(pairs_of(2)).tolist() == [0.5, 0.5]
    with pytest.raises(PbrlBenchError, match="outside {0, 0.5, 1, nan}"):
        Oracle(STAR, Third(), 4, np.random.default_rng(0)).label(pairs_of(2))


def test_counts_given_as_digits_become_integers():
    """A count written as digits (a dict config built from text) is stored as the int it names,
    so the loop's arithmetic on it never meets a string."""
    config = TrialConfig(env="star-mdp", strategy="oprl-uniform", budget="8", eval_pairs="2", batch_size=" 4")
    assert (config.budget, config.eval_pairs, config.batch_size) == (8, 2, 4)
    with pytest.raises(PbrlBenchError, match="eval_pairs must be a positive integer"):
        TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=8, eval_pairs="two")
