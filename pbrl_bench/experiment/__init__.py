"""The parts of an experiment: trial configs and their defaults, suites, datasets, the oracle,
evaluation and the strategy's side of a trial (the loop that composes them is
:mod:`pbrl_bench.trial`)."""
