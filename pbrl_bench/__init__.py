"""pbrl-bench: a plugin-based benchmark harness for preference elicitation in offline RL.

Public API::

    import pbrl_bench
    pbrl_bench.environments()   # {name: Environment}
    pbrl_bench.strategies()     # {name: ElicitationStrategy factory}
    pbrl_bench.labellers(); pbrl_bench.learners(); pbrl_bench.suites()
    pbrl_bench.run_trial(config)  # one trial in-process -> curve (pandas DataFrame)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pbrl_bench.environment import Environment
from pbrl_bench.errors import BudgetExceededError, PbrlBenchError, SuiteError, UnknownNameError
from pbrl_bench.labeller import Labeller
from pbrl_bench.learner import PolicyLearner
from pbrl_bench.models import RewardEnsemble, TabularTransitionEnsemble
from pbrl_bench.objective import Objective
from pbrl_bench.oracle import Oracle
from pbrl_bench.policy import Policy, TabularPolicy
from pbrl_bench.registry import hookimpl
from pbrl_bench.strategy import ElicitationContext, ElicitationStrategy, OnlineContext
from pbrl_bench.tabular import TabularMDP
from pbrl_bench.tabular_env import TabularEnvironment
from pbrl_bench.trajectories import PreferencePairs, Trajectories

__version__ = "0.1.0"


def environments() -> dict[str, Environment]:
    """Every installed environment, instantiated: ``{name: Environment}``."""
    from pbrl_bench import registry

    return {name: factory() for name, factory in registry.factories("environment").items()}


def strategies() -> dict[str, type[ElicitationStrategy]]:
    """``{name: factory}`` of every installed elicitation strategy."""
    from pbrl_bench import registry

    return registry.factories("strategy")


def labellers() -> dict[str, type[Labeller]]:
    """``{name: factory}`` of every installed labeller."""
    from pbrl_bench import registry

    return registry.factories("labeller")


def learners() -> dict[str, type[PolicyLearner]]:
    """``{name: factory}`` of every installed policy learner."""
    from pbrl_bench import registry

    return registry.factories("learner")


def suites() -> dict[str, Path]:
    """``{name: path}`` of every installed suite file."""
    from pbrl_bench import registry

    return registry.factories("suite")


def run_trial(config: Any, trial_dir: str | Path | None = None):
    """Run one trial in-process; ``config`` is a :class:`TrialConfig` or its dict."""
    from pbrl_bench.loop import run_trial as _run_trial

    return _run_trial(config, trial_dir=trial_dir)


__all__ = [
    "BudgetExceededError", "ElicitationContext", "ElicitationStrategy", "Environment",
    "Labeller", "Objective", "OnlineContext", "Oracle", "PbrlBenchError", "Policy",
    "PolicyLearner", "PreferencePairs", "RewardEnsemble", "SuiteError", "TabularEnvironment",
    "TabularMDP", "TabularPolicy", "TabularTransitionEnsemble", "Trajectories",
    "UnknownNameError", "environments", "hookimpl", "labellers", "learners", "run_trial",
    "strategies", "suites",
]
