"""The plugin's own test: the pbrl-bench contract check (run with ``pytest`` in this folder)."""

from pbrl_bench_example_strategy import DiversePairs

from pbrl_bench.testing import check_strategy


def test_contract():
    check_strategy(DiversePairs)


def test_contract_on_gridworld():
    check_strategy(DiversePairs, env_name="gridworld", budget=6)
