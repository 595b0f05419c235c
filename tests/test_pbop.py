"""PbOP's optimism bonus: the trial's λ_T by default, or a coefficient of its own."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench_plugins.strategies.pbop import PbOP


def test_the_bonus_is_lambda_T_unless_given():
    context = SimpleNamespace(lambda_T=0.5)
    assert PbOP().transition_coef(context) == 0.5
    assert PbOP(bonus=0.05).transition_coef(context) == 0.05
    assert PbOP(bonus=0).transition_coef(context) == 0.0


@pytest.mark.parametrize("bad", [-1, float("inf"), "big", True])
def test_a_bad_bonus_is_a_one_line_error(bad):
    with pytest.raises(PbrlBenchError, match="bonus must be a finite number >= 0"):
        PbOP(bonus=bad)


def test_the_bonus_changes_the_trial_and_keeps_the_max_u_P_choice():
    """A trial with a bonus of its own runs, scores otherwise than the default, and still
    picks pairs by u_P (the class's preference optimism is untouched)."""
    base = dict(env="star-mdp", strategy="pbop", budget=8, seed=0)
    default = pbrl_bench.run_trial(base)
    own = pbrl_bench.run_trial({**base, "strategy_params": {"bonus": 0.0}})
    assert PbOP(bonus=0.0).optimism is True
    assert default["n_prefs"].tolist() == own["n_prefs"].tolist()
    assert not default["value"].equals(own["value"])
