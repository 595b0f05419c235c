"""Contract checks for plugin authors: one check per rule of each plugin kind's contract.

See :mod:`pbrl_bench.testing.checks`; the toy plugins they run against are in
:mod:`pbrl_bench.testing.toy`.
"""

from pbrl_bench.testing.checks import (
    Check,
    check_environment,
    check_labeller,
    check_learner,
    check_model,
    check_strategy,
    check_suite,
    environment_checks,
    labeller_checks,
    learner_checks,
    model_checks,
    parametrize_with_checks,
    strategy_checks,
    suite_checks,
)

__all__ = [
    "Check", "check_environment", "check_labeller", "check_learner", "check_model", "check_strategy",
    "check_suite", "environment_checks", "labeller_checks", "learner_checks", "model_checks",
    "parametrize_with_checks", "strategy_checks", "suite_checks",
]
