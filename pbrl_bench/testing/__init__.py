"""Contract checks for plugin authors (as scikit-learn's ``check_estimator``): one module per
plugin kind, one :class:`Check` per rule of its contract.

``*_checks(plugin)`` yields a kind's rules and ``check_*(plugin)`` runs them all, raising
:class:`AssertionError` with a one-line message naming the broken rule. In a pytest suite,
:func:`parametrize_with_checks` makes each check its own test::

    from pbrl_bench.testing import check_strategy, parametrize_with_checks, strategy_checks

    def test_my_strategy():
        check_strategy(MyStrategy)

    @parametrize_with_checks(strategy_checks(MyStrategy))
    def test_my_strategy_rule(check):
        check()

Modules: :mod:`~pbrl_bench.testing.environments`, :mod:`~pbrl_bench.testing.strategies`,
:mod:`~pbrl_bench.testing.labellers`, :mod:`~pbrl_bench.testing.learners`,
:mod:`~pbrl_bench.testing.models`, :mod:`~pbrl_bench.testing.suites`, and what they share in
:mod:`~pbrl_bench.testing.base`. Strategy, learner and model checks run against the toy plugins of
:mod:`pbrl_bench.testing.toy` and the toy chain of :mod:`pbrl_bench.testing.chain.environment`,
handed to :func:`pbrl_bench.run_trial` as plugin objects: no check depends on which other plugins
are installed, and none modifies the registry. The checks are fast (seconds each on a laptop CPU)
and need no Ray; a strategy's ``sealable`` rule runs one trial sealed.
"""

from pbrl_bench.testing.base import Check, parametrize_with_checks
from pbrl_bench.testing.environments import check_environment, environment_checks
from pbrl_bench.testing.labellers import check_labeller, labeller_checks
from pbrl_bench.testing.learners import check_learner, learner_checks
from pbrl_bench.testing.models import check_model, model_checks
from pbrl_bench.testing.strategies import check_strategy, strategy_checks
from pbrl_bench.testing.suites import check_suite, suite_checks

__all__ = [
    "Check", "check_environment", "check_labeller", "check_learner", "check_model", "check_strategy",
    "check_suite", "environment_checks", "labeller_checks", "learner_checks", "model_checks",
    "parametrize_with_checks", "strategy_checks", "suite_checks",
]
