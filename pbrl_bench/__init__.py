"""pbrl-bench: a plugin-based benchmark harness for preference elicitation in offline RL.

Everything a plugin needs is importable from here (plugins import nothing
else of ``pbrl_bench`` but :mod:`pbrl_bench.testing`)::

    import pbrl_bench
    pbrl_bench.environments()   # {name: Environment}
    pbrl_bench.strategies()     # {name: ElicitationStrategy factory}
    pbrl_bench.labellers(); pbrl_bench.learners(); pbrl_bench.model_families(); pbrl_bench.suites()
    pbrl_bench.run_trial(config)  # one trial in-process -> curve (pandas DataFrame)

Names are imported on first use, so ``import pbrl_bench`` is cheap; the plugin listings are
read-only mappings that import a plugin's factory only when it is looked up.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbrl_bench.version import __version__

_EXPORTS = {
    "pbrl_bench.api.errors": ("BudgetExceededError", "DuplicatePluginError", "PbrlBenchError", "SuiteError",
                              "UnknownNameError"),
    "pbrl_bench.api.hooks": ("hookimpl",),
    "pbrl_bench.api.registry": ("EnvironmentFactory", "LabellerFactory", "LearnerFactory", "ModelFamilyFactory",
                                "StrategyFactory"),
    "pbrl_bench.api.trajectories": ("PreferencePairs", "Trajectories"),
    "pbrl_bench.api.policy": ("IndexedPolicy", "Policy", "TabularPolicy", "UniformRandomPolicy", "inverse_cdf"),
    "pbrl_bench.api.tabular": ("TabularMDP",),
    "pbrl_bench.api.objective": ("Objective", "ObjectiveTerms", "RewardModel", "StepReward", "TrueReward"),
    "pbrl_bench.api.model": ("BoxModel", "EnumerableModel", "FactoredModel", "Featurizer", "LearnedModel",
                             "ModelFamily", "ModelSpec", "SteppableModel"),
    "pbrl_bench.api.environment": ("BatchStep", "Environment", "EnvironmentDefaults"),
    "pbrl_bench.api.references": ("ReferenceValues",),
    "pbrl_bench.api.pictures": ("grid_svg", "html_table", "line_plot_svg", "state_chips", "steps_table",
                                 "trajectory_table"),
    "pbrl_bench.api.features": ("FeatureTable", "StepConcatenation"),
    "pbrl_bench.api.labeller": ("EQUAL", "FIRST", "Labeller", "Queries", "SECOND", "SKIP", "answer_names",
                                "skipped"),
    "pbrl_bench.api.learner": ("PolicyLearner",),
    "pbrl_bench.api.strategy": ("CANDIDATE_STARTS", "ElicitationContext", "ElicitationStrategy", "OnlineContext"),
    "pbrl_bench.mdp.tabular": ("MDPGymEnv", "backward_induction", "greedy_probs",
                               "optimal_policy_of", "policy_value"),
    "pbrl_bench.mdp.environment": ("Behaviour", "MDPEnvironment", "U_T_UNSEEN", "collect_episodes",
                                   "register_gym"),
    "pbrl_bench.mdp.rollout": ("rollout", "rollout_gym"),
    "pbrl_bench.models.ensemble": ("EnsembleMLP", "bootstrap_weights", "train"),
    "pbrl_bench.models.uncertainty": ("max_pairwise", "preference_uncertainty", "reward_uncertainty"),
    "pbrl_bench.models.reward": ("RewardEnsemble",),
    "pbrl_bench.models.objective": ("ObjectiveRecipe", "learned_reward", "step_objective"),
    "pbrl_bench.models.cache": ("fit_key", "load_cached", "save_atomically"),
    "pbrl_bench.models.enumerable": ("EnumerableTableModel",),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

if TYPE_CHECKING:
    from pbrl_bench.api.environment import BatchStep, Environment, EnvironmentDefaults
    from pbrl_bench.api.errors import (
        BudgetExceededError,
        DuplicatePluginError,
        PbrlBenchError,
        SuiteError,
        UnknownNameError,
    )
    from pbrl_bench.api.features import FeatureTable, StepConcatenation
    from pbrl_bench.api.hooks import hookimpl
    from pbrl_bench.api.labeller import EQUAL, FIRST, SECOND, SKIP, Labeller, Queries, answer_names, skipped
    from pbrl_bench.api.learner import PolicyLearner
    from pbrl_bench.api.model import (
        BoxModel,
        EnumerableModel,
        FactoredModel,
        Featurizer,
        LearnedModel,
        ModelFamily,
        ModelSpec,
        SteppableModel,
    )
    from pbrl_bench.api.objective import Objective, ObjectiveTerms, RewardModel, StepReward, TrueReward
    from pbrl_bench.api.pictures import (
        grid_svg,
        html_table,
        line_plot_svg,
        state_chips,
        steps_table,
        trajectory_table,
    )
    from pbrl_bench.api.policy import IndexedPolicy, Policy, TabularPolicy, UniformRandomPolicy, inverse_cdf
    from pbrl_bench.api.references import ReferenceValues
    from pbrl_bench.api.registry import (
        EnvironmentFactory,
        LabellerFactory,
        LearnerFactory,
        ModelFamilyFactory,
        StrategyFactory,
    )
    from pbrl_bench.api.strategy import CANDIDATE_STARTS, ElicitationContext, ElicitationStrategy, OnlineContext
    from pbrl_bench.api.tabular import TabularMDP
    from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
    from pbrl_bench.mdp.environment import (
        U_T_UNSEEN,
        Behaviour,
        MDPEnvironment,
        collect_episodes,
        register_gym,
    )
    from pbrl_bench.mdp.rollout import rollout, rollout_gym
    from pbrl_bench.mdp.tabular import (
        MDPGymEnv,
        backward_induction,
        greedy_probs,
        optimal_policy_of,
        policy_value,
    )
    from pbrl_bench.models.cache import fit_key, load_cached, save_atomically
    from pbrl_bench.models.ensemble import EnsembleMLP, bootstrap_weights, train
    from pbrl_bench.models.enumerable import EnumerableTableModel
    from pbrl_bench.models.objective import ObjectiveRecipe, learned_reward, step_objective
    from pbrl_bench.models.reward import RewardEnsemble
    from pbrl_bench.models.uncertainty import max_pairwise, preference_uncertainty, reward_uncertainty


RENAMED = {"TabularEnvironment": "MDPEnvironment", "TabularEnv": "MDPGymEnv", "TableModel": "EnumerableTableModel"}
"""Old public names that still resolve, with a ``DeprecationWarning``, for one release."""


def __getattr__(name: str) -> Any:
    if name in RENAMED:
        warnings.warn(f"pbrl_bench.{name} is now pbrl_bench.{RENAMED[name]}; the old name goes in the next "
                      "release", DeprecationWarning, stacklevel=2)
        return __getattr__(RENAMED[name])
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'pbrl_bench' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


def environments() -> dict[str, Environment]:
    """Every installed environment, instantiated: ``{name: Environment}``."""
    from pbrl_bench.api import registry

    return {name: registry.environment(name) for name in registry.registry()["environment"]}


def strategies() -> Mapping[str, StrategyFactory]:
    """``{name: factory}`` of every installed elicitation strategy."""
    from pbrl_bench.api import registry

    return registry.factories("strategy")


def labellers() -> Mapping[str, LabellerFactory]:
    """``{name: factory}`` of every installed labeller."""
    from pbrl_bench.api import registry

    return registry.factories("labeller")


def learners() -> Mapping[str, LearnerFactory]:
    """``{name: factory}`` of every installed policy learner (its back-end imported when it is looked up)."""
    from pbrl_bench.api import registry

    return registry.factories("learner")


def model_families() -> Mapping[str, ModelFamilyFactory]:
    """``{name: factory}`` of every installed model family."""
    from pbrl_bench.api import registry

    return registry.factories("model")


def suites() -> Mapping[str, Path]:
    """``{name: path}`` of every installed suite file."""
    from pbrl_bench.api import registry

    return registry.factories("suite")


def run_trial(config: Any, trial_dir: str | Path | None = None, plugins: dict[str, Any] | None = None,
              sealed: bool = False) -> Any:
    """Run one trial in-process; ``config`` is a :class:`~pbrl_bench.experiment.config.TrialConfig` or
    its dict. ``plugins`` ``{kind: factory}`` supplies plugin objects directly (kinds ``environment``,
    ``strategy``, ``labeller``, ``learner``, ``model``) instead of looking the config's names up.
    ``sealed``: run the strategy in a sealed worker, as the ``run`` and ``elicit`` commands do
    (docs/architecture.md, "Sealed mode")."""
    from pbrl_bench.trial.loop import run_trial as _run_trial

    return _run_trial(config, trial_dir=trial_dir, plugins=plugins, sealed=sealed)


__all__ = sorted([*_MODULE_OF, "environments", "labellers", "learners", "model_families", "run_trial",
                  "strategies", "suites", "__version__"])
