"""Aggregates across tasks (IQM, performance profiles, probability of improvement), against values
computed by hand on small fixtures."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pbrl_bench.report import aggregates


def test_iqm_cuts_a_quarter_from_each_end():
    assert aggregates.iqm(np.array([8, 1, 7, 2, 6, 3, 5, 4])) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    # n = 10: ⌊10/4⌋ = 2 cut from each end, the mean of 3..8
    assert aggregates.iqm(np.arange(1, 11)) == pytest.approx(5.5)
    assert aggregates.iqm(np.array([0, 0, 0, 100])) == pytest.approx(0.0)  # the outlier is cut
    assert aggregates.iqm(np.array([7.0])) == pytest.approx(7.0)
    assert aggregates.iqm(np.array([[1, 2, 3, 100], [4, 4, 4, 4]]), axis=1) == pytest.approx([2.5, 4.0])


def test_the_bootstrap_resamples_runs_within_each_task():
    rng = np.random.default_rng(0)
    # one run per task: every stratified draw is the data itself, so the CI has no width
    # (a bootstrap pooled over tasks would mix 0 and 100 and spread)
    assert aggregates.iqm_ci([np.array([0.0]), np.array([100.0])], rng) == (50.0, 50.0, 50.0)
    draws = aggregates.resample([np.array([1.0, 2.0]), np.array([10.0, 20.0, 30.0])], 500, rng)
    assert [d.shape for d in draws] == [(500, 2), (500, 3)]
    assert set(np.unique(draws[0])) == {1.0, 2.0} and set(np.unique(draws[1])) == {10.0, 20.0, 30.0}


def test_the_iqm_ci_holds_the_point_and_narrows_with_runs():
    rng = np.random.default_rng(1)
    few = [rng.normal(50, 10, 5), rng.normal(60, 10, 5)]
    many = [rng.normal(50, 10, 80), rng.normal(60, 10, 80)]
    point, low, high = aggregates.iqm_ci(few, np.random.default_rng(0))
    assert low <= point <= high
    _, low_many, high_many = aggregates.iqm_ci(many, np.random.default_rng(0))
    assert high_many - low_many < high - low


def test_the_performance_profile_averages_each_tasks_fraction_above_tau():
    tasks = [np.array([10.0, 50.0, 90.0]), np.array([0.0, 100.0])]
    taus = np.array([0.0, 50.0, 95.0, 100.0])
    # τ = 0: 3/3 and 1/2; τ = 50: 1/3 (strictly above) and 1/2; τ = 95: 0 and 1/2; τ = 100: none
    assert aggregates.profile(tasks, taus) == pytest.approx([0.75, 5 / 12, 0.25, 0.0])
    low, high = aggregates.profile_band(tasks, np.random.default_rng(0), taus)
    assert (low <= aggregates.profile(tasks, taus) + 1e-12).all() and (high >= low).all()
    assert low[-1] == high[-1] == 0.0


def test_the_probability_of_improvement_counts_ties_half_and_averages_tasks():
    # task 1: x = [1, 3] against y = [2, 2]: 3 beats both, 1 neither -> 2/4
    # task 2: x = [5] against y = [5, 4]: a tie (½) and a win (1) -> 3/4
    x, y = [np.array([1.0, 3.0]), np.array([5.0])], [np.array([2.0, 2.0]), np.array([5.0, 4.0])]
    assert aggregates.improvement(x, y) == pytest.approx((0.5 + 0.75) / 2)
    assert aggregates.improvement(y, x) == pytest.approx(1 - (0.5 + 0.75) / 2)  # P(X>Y) + P(Y>X) = 1
    p, low, high = aggregates.improvement_ci([np.full(6, 90.0)], [np.full(6, 10.0)], np.random.default_rng(0))
    assert (p, low, high) == (1.0, 1.0, 1.0)


def _runs(strategy: str, env: str, scores: list[float], labeller: str = "bradley-terry") -> pd.DataFrame:
    """One checkpoint per seed at N_p = 0 and the final score at N_p = 10."""
    return pd.concat([pd.DataFrame({
        "env": env, "dataset": "paper", "strategy": strategy, "labeller": labeller, "learner": "tabular-dp",
        "seed": seed, "online": False, "n_prefs": [0, 10], "score": [0.0, score], "value": 0.0, "stderr": 0.0})
        for seed, score in enumerate(scores)], ignore_index=True)


@pytest.fixture
def curves() -> pd.DataFrame:
    return pd.concat([
        _runs("a", "star-mdp", [10, 20, 30, 40]), _runs("a", "gridworld", [50, 60, 70, 80]),
        _runs("b", "star-mdp", [15, 15, 15, 15]), _runs("b", "gridworld", [55, 55, 95, 95]),
    ], ignore_index=True)


def test_the_boards_tables_use_the_final_score_of_each_run(curves):
    table = aggregates.iqm_table(curves).set_index("strategy")
    # a's 8 runs sorted: 10 20 | 30 40 50 60 | 70 80 -> 45; b's: 15 15 | 15 15 55 55 | 95 95 -> 35
    assert table.loc["a", "iqm"] == pytest.approx(45.0) and table.loc["b", "iqm"] == pytest.approx(35.0)
    assert (table["tasks"] == 2).all() and (table["runs"] == 8).all()
    assert list(table.index) == ["a", "b"]  # best IQM first
    better = aggregates.improvement_table(curves).set_index(["x", "y", "task"])
    # star-mdp: a beats 15 in 3 of 4 runs -> 0.75; gridworld: a = 50..80 against 55, 55, 95, 95:
    # 50 wins 0, 60 wins 2, 70 wins 2, 80 wins 2 -> 6/16; all: (0.75 + 0.375) / 2
    assert better.loc[("a", "b", "star-mdp/paper/tabular-dp"), "p"] == pytest.approx(0.75)
    assert better.loc[("a", "b", "gridworld/paper/tabular-dp"), "p"] == pytest.approx(0.375)
    assert better.loc[("a", "b", "all"), "p"] == pytest.approx(0.5625)
    assert better.loc[("b", "a", "all"), "p"] == pytest.approx(0.4375)
    profiles = aggregates.profile_table(curves).set_index(["strategy", "tau"])
    # τ = 50: a has 0/4 on star-mdp and 3/4 on gridworld above it
    assert profiles.loc[("a", 50.0), "fraction"] == pytest.approx(0.375)


def test_the_markdown_section_gives_each_labellers_iqm_and_improvements(curves, tmp_path):
    both = pd.concat([curves, _runs("a", "star-mdp", [90, 90, 90, 90], labeller="deterministic")])
    text = aggregates.to_markdown(both)
    assert "**Labeller `bradley-terry`**" in text and "**Labeller `deterministic`**" in text
    assert "| a | 2 | 8 | 45.0 [" in text and "0.56 [" in text
    assert "| a | 1 | 4 | 90.0 [90.0, 90.0] | – |" in text  # one strategy: nothing to improve on
    paths = aggregates.plot_profiles(both, tmp_path / "demo")
    assert [p.name for p in paths] == ["demo-profiles-bradley-terry.png", "demo-profiles-deterministic.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert aggregates.to_markdown(curves.iloc[:0]) == ""


def test_the_probability_of_improvement_per_claim_counts_fewer_preferences_as_better():
    def seeds(strategy: str, finals: list[float], reach_at: list[int]) -> pd.DataFrame:
        """Seed s scores 0, then 90 from N_p = reach_at[s] (never, past 10), ending at finals[s]."""
        return pd.concat([pd.DataFrame({
            "env": "star-mdp", "dataset": "paper", "strategy": strategy, "labeller": "bradley-terry",
            "learner": "tabular-dp", "seed": s, "online": False, "n_prefs": [0, 5, 10],
            "score": [0.0, 90.0 if at <= 5 else 0.0, final if at <= 10 else 10.0], "value": 0.0, "stderr": 0.0})
            for s, (final, at) in enumerate(zip(finals, reach_at))], ignore_index=True)

    curves = pd.concat([seeds("a", [90, 90], [5, 5]), seeds("b", [90, 90], [10, 99])], ignore_index=True)
    claims = {"claims": [{"claim": "a ahead of b", "section": "T", "kind": "ahead", "env": "star-mdp",
                          "paper": "–", "page": "–", "pairs": [["a", "b"]],
                          "measure": ["np_to_eps", "final_score"]},
                         {"claim": "a trend", "section": "T", "kind": "trend", "env": "star-mdp", "paper": "–",
                          "page": "–", "datasets": ["paper", "x"], "strategies": ["a"]}]}
    table = aggregates.claim_table(curves, claims).set_index("measure")
    # N_p to 80: a = [5, 5], b = [10, 10 (censored at the budget)]: a needs fewer in all 4 pairs
    assert table.loc["np_to_eps", "p"] == pytest.approx(1.0)
    # final scores: a = [90, 90], b = [90, 10]: 2 ties (½ each) and 2 wins -> 3/4
    assert table.loc["final_score", "p"] == pytest.approx(0.75)
    assert len(table) == 2  # the trend claim names no pair
    assert "| T | a ahead of b | `final_score` | bradley-terry | a | b | 0.75 [" in aggregates.claims_markdown(
        table.reset_index())
