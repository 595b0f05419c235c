"""Same config + same seed => the same curve, bit for bit (tabular envs); seeds matter."""

from __future__ import annotations

import pandas as pd
import pytest

import pbrl_bench


def run(tmp_path, name: str, **config):
    folder = tmp_path / name
    curve = pbrl_bench.run_trial(config, trial_dir=folder)
    return curve, (folder / "queries.jsonl").read_text()


@pytest.mark.parametrize("strategy", ["oprl-uniform", "oprl-uncertainty", "sim-oprl", "pbop"])
def test_same_seed_same_curve_and_queries(strategy, tmp_path):
    config = dict(env="gridworld", strategy=strategy, budget=8, seed=2)
    first, first_queries = run(tmp_path, "a", **config)
    second, second_queries = run(tmp_path, "b", **config)
    pd.testing.assert_frame_equal(first, second, check_exact=True)
    assert first_queries == second_queries
    assert len(first_queries.splitlines()) == 8


def test_different_seeds_give_different_curves(tmp_path):
    curves = [
        run(tmp_path, f"seed{seed}", env="gridworld", strategy="oprl-uniform", budget=8, seed=seed)
        for seed in (0, 1)
    ]
    (a, a_queries), (b, b_queries) = curves
    assert a_queries != b_queries
    assert not a["score"].equals(b["score"])


def test_references_are_reproducible():
    config = dict(env="gridworld", strategy="references", kind="references", budget=1, seed=4)
    pd.testing.assert_frame_equal(
        pbrl_bench.run_trial(config), pbrl_bench.run_trial(config), check_exact=True
    )
