"""HalfCheetah in a benchmark: D4RL's references fix the score, and queries are 50-step segments
(offline ones cut from the episodes, simulated and true ones rolled out for 50 steps)."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import Trajectories
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.evaluation import reference_values
from pbrl_bench_plugins.environments.halfcheetah.environment import HalfCheetah

GAUSSIAN = pbrl_bench.model_families()["gaussian"]
TINY = {"environment": functools.partial(HalfCheetah, dataset_steps=2000),
        "model": functools.partial(GAUSSIAN, hidden=(32, 32), steps=50, refit_steps=5)}
SAC_PARAMS = {"steps": 200, "warm_steps": 100, "n_envs": 20}


def test_segments_cut_each_trajectory_into_consecutive_pieces():
    obs = np.arange(16, dtype=float).reshape(2, 8, 1)
    actions = np.arange(14).reshape(2, 7, 1)
    data = Trajectories(obs, actions, np.array([7, 7]), "offline").cut(np.array([7, 4]))
    pieces = data.segments(3)
    assert pieces.lengths.tolist() == [3, 3, 1, 3, 1] and pieces.horizon == 3
    assert pieces.observations[:, :, 0].tolist() == [[0, 1, 2, 3], [3, 4, 5, 6], [6, 7, 7, 7],
                                                     [8, 9, 10, 11], [11, 12, 12, 12]]
    assert pieces.actions[:, :, 0].tolist() == [[0, 1, 2], [3, 4, 5], [6, 6, 6], [7, 8, 9], [10, 10, 10]]


def test_the_score_is_d4rls_normalised_score():
    refs = reference_values(HalfCheetah(dataset_steps=2000))
    assert (refs.random, refs.optimal) == (-280.178953, 12135.0)
    assert refs.score(12135.0) == 100 and refs.score(-280.178953) == 0


def test_the_references_trial_takes_the_declared_values_and_evaluates_pi_star_offline():
    config = {"env": "halfcheetah", "dataset": "random", "strategy": "references", "kind": "references",
              "budget": 1, "seed": 0, "learner_params": SAC_PARAMS}
    rows = pbrl_bench.run_trial(config, plugins=TINY).set_index("strategy")
    assert rows.loc["pi-star", "value"] == 12135.0 and rows.loc["pi-star", "score"] == 100
    assert rows.loc["random", "value"] == -280.178953 and rows.loc["random", "score"] == 0
    for name in ("pi-star-offline", "pessimism-only", "zero-reward"):  # Monte Carlo in the true env
        assert np.isfinite(rows.loc[name, "score"]) and rows.loc[name, "stderr"] > 0


def trial(strategy: str) -> dict:
    return {"env": "halfcheetah", "dataset": "random", "strategy": strategy, "budget": 2, "batch_size": 2,
            "seed": 0, "learner_params": SAC_PARAMS}


@pytest.fixture(scope="module")
def unsealed(tmp_path_factory):
    """``unsealed(strategy)``: ``(curve, folder)`` of the strategy's tiny trial, run once a module."""
    runs: dict[str, tuple] = {}

    def run(strategy: str) -> tuple:
        if strategy not in runs:
            folder = tmp_path_factory.mktemp(strategy)
            runs[strategy] = pbrl_bench.run_trial(trial(strategy), trial_dir=folder, plugins=TINY), folder
        return runs[strategy]
    return run


@pytest.mark.parametrize("strategy", ["oprl-uniform", "oprl-uncertainty", "sim-oprl", "pbop"])
def test_queries_are_50_step_segments(strategy, unsealed):
    curve, folder = unsealed(strategy)
    assert curve["n_prefs"].tolist() == [0, 2]
    queries = [json.loads(line) for line in (folder / "queries.jsonl").read_text().splitlines()]
    env = TINY["environment"]()
    env.name = "halfcheetah"
    episodes = load_offline(env, "random", 0).observations
    source, starts = {"oprl-uniform": ("offline", episodes[:, :-1:50]),  # where the segments begin
                      "oprl-uncertainty": ("offline", episodes[:, :-1:50]),
                      "sim-oprl": ("simulated", episodes[:, :1]),  # the data's initial states
                      "pbop": ("rollout", None)}[strategy]  # the true env's resets
    for query in queries:
        assert query["first_source"] == query["second_source"] == source
        for side in ("first", "second"):
            assert query[f"{side}_scored_decisions"] == 50 and len(query[side]["actions"]) == 50
            obs = np.asarray(query[side]["observations"])
            if starts is not None:
                assert (starts.reshape(-1, 17) == obs[0]).all(axis=1).any()
            step = env.reward(obs[:-1], np.asarray(query[side]["actions"]), obs[1:])
            assert query[f"{side}_return"] == pytest.approx(step.sum())  # the true reward on the segment


def test_a_sealed_trial_gives_the_unsealed_curve(unsealed, tmp_path):
    """Sealed, PbOP's 50-step rollouts run in the trusted process and the SAC policies cross to it
    (pickled as their networks)."""
    sealed = pbrl_bench.run_trial(trial("pbop"), trial_dir=tmp_path, plugins=TINY, sealed=True)
    plain, folder = unsealed("pbop")
    columns = ["n_prefs", "score", "value", "stderr"]
    assert sealed[columns].equals(plain[columns])
    logs = [[json.loads(line) for line in (path / "queries.jsonl").read_text().splitlines()]
            for path in (tmp_path, folder)]
    assert [q["first"] for q in logs[0]] == [q["first"] for q in logs[1]]
