"""An environment's metadata as typed specs: ``EnvironmentDefaults`` (a dict still works for one
release, with a warning), the optional hooks declared on the ABC, and the contract rule that was
only met at run time (an environment without ``tabular_mdp()`` gives the score's scale)."""

from __future__ import annotations

import dataclasses
import warnings

import pytest

import pbrl_bench
from pbrl_bench import EnvironmentDefaults, PbrlBenchError, ReferenceValues
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import check_variant
from pbrl_bench.experiment.defaults import HARNESS_DEFAULTS, resolve
from pbrl_bench.testing import environment_checks, toy
from pbrl_bench.testing.chain.environment import ChainEnvironment, toy_plugins

ENVIRONMENTS = pbrl_bench.environments()
StarMDP = type(ENVIRONMENTS["star-mdp"])

# The ``defaults`` dicts of the first-party environments before they were typed (git main, 23cf89d).
BEFORE = {
    "star-mdp": {"transition_model": "linear", "reward_model": "linear", "labeller": "bradley-terry",
                 "learner": "tabular-dp"},
    "gridworld": {"transition_model": "mlp", "labeller": "bradley-terry", "learner": "tabular-dp"},
    "sepsis": {"batch_size": 100, "lambda_T": 1.0, "lambda_R": 1.0, "transition_model": "mlp",
               "labeller": "bradley-terry", "learner": "tabular-dp"},
    "minigrid-fourrooms": {"batch_size": 10, "lambda_T": 0.3, "transition_model": "factored",
                           "model_options": {"joint": ((0, 1),), "relative": ((0, 3), (1, 4))},
                           "labeller": "bradley-terry", "learner": "factored-dp"},
    "halfcheetah": {"transition_model": "gaussian", "labeller": "bradley-terry", "learner": "sb3-sac"},
}
CHAIN = {"transition_model": toy.NAMES["model"], "labeller": toy.NAMES["labeller"],
         "learner": toy.NAMES["learner"]}


def blank(env: str) -> TrialConfig:
    return TrialConfig(env=env, strategy="oprl-uniform", budget=4)


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_typed_defaults_read_as_the_dicts_did(name):
    env = ENVIRONMENTS[name]
    old = BEFORE[name]
    assert isinstance(env.defaults, EnvironmentDefaults)
    assert env.defaults.given() == old
    settings = dataclasses.asdict(resolve(blank(name), env))
    assert settings == {**HARNESS_DEFAULTS, **{k: v for k, v in old.items() if k != "model_options"}}
    assert old.get("model_options", {}).items() <= env.model_options().items()


def test_the_toy_chain_names_the_toy_plugins():
    assert ChainEnvironment.defaults is not None and ChainEnvironment.defaults.given() == CHAIN


def test_a_dict_of_defaults_warns_once_and_still_runs():
    warning = r"Legacy\.defaults is a dict: give a pbrl_bench\.EnvironmentDefaults"
    with pytest.warns(DeprecationWarning, match=warning):
        class Legacy(ChainEnvironment):
            defaults = {**CHAIN, "batch_size": 3, "lambda_T": 0.25, "model_options": {"unused": 1}}

    typed = EnvironmentDefaults(**CHAIN, batch_size=3, lambda_T=0.25, model_options={"unused": 1})
    assert Legacy.defaults == typed
    with warnings.catch_warnings(record=True) as later:
        warnings.simplefilter("always")
        env = Legacy()
        assert resolve(blank("legacy"), env).batch_size == 3 and env.model_options()["unused"] == 1
        curve = pbrl_bench.run_trial({"env": "legacy", "strategy": "oprl-uniform", "budget": 6},
                                     plugins=toy_plugins(environment=Legacy))
    assert curve["n_prefs"].tolist() == [0, 3, 6]  # in rounds of the dict's batch_size
    assert not [w for w in later if "defaults is a dict" in str(w.message)]  # converted once, at the class


@pytest.mark.parametrize("defaults, message", [
    ({**CHAIN, "batch": 3}, "unknown setting 'batch'"),
    ({"labeller": "x", "learner": "y"}, "missing setting 'transition_model'"),
])
def test_a_bad_dict_of_defaults_is_one_line_naming_the_key_and_the_allowed_ones(defaults, message):
    with pytest.raises(PbrlBenchError) as caught:
        type("Bad", (ChainEnvironment,), {"defaults": defaults})
    line = str(caught.value)
    assert message in line and "\n" not in line
    assert line.endswith("allowed: transition_model, labeller, learner, batch_size, lambda_T, lambda_R, "
                         "reward_model, termination, count_skips, model_options "
                         "(required: transition_model, labeller, learner)")


def test_defaults_of_another_type_are_refused_in_one_line():
    with pytest.raises(PbrlBenchError, match=r"Bad\.defaults must be a pbrl_bench\.EnvironmentDefaults, got list"):
        type("Bad", (ChainEnvironment,), {"defaults": ["mlp"]})


def test_an_environment_without_defaults_leaves_the_plugins_to_the_trial():
    class Plain(ChainEnvironment):
        defaults = None

    env = Plain()
    env.name = "plain"
    assert env.model_options() == {"unseen": "max"}
    with pytest.raises(PbrlBenchError, match="environment 'plain' names no default transition_model; "
                                             "set transition_model in the trial or suite"):
        resolve(blank("plain"), env)
    named = dataclasses.replace(blank("plain"), **CHAIN)
    assert resolve(named, env).labeller == CHAIN["labeller"]


def test_the_harness_asks_the_environment_which_datasets_it_builds():
    star = ENVIRONMENTS["star-mdp"]
    assert all(star.accepts_dataset(v) for v in ("paper", "size-20", "mix-0.5"))
    assert not star.accepts_dataset("sizes-20")
    with pytest.raises(PbrlBenchError, match="unknown dataset 'sizes-20' for environment 'star-mdp'; "
                                             "allowed: paper, size-\\*, mix-\\*"):
        check_variant(star, "sizes-20")

    class PaperOnly(StarMDP):
        def accepts_dataset(self, variant):
            return variant == "paper"

    with pytest.raises(PbrlBenchError, match="unknown dataset 'size-20'"):
        check_variant(PaperOnly(), "size-20")


def test_a_dataset_sits_on_a_sweep_only_where_the_environment_says():
    assert ENVIRONMENTS["star-mdp"].dataset_coordinate("size-20") == ("offline episodes", 20.0)
    assert ENVIRONMENTS["star-mdp"].dataset_coordinate("paper") is None
    assert ENVIRONMENTS["gridworld"].dataset_coordinate("paper") is None  # the declared default


class Unscaled(StarMDP):
    """No exact MDP, no optimal policy, no reference returns: nothing fixes the score's 100."""

    def tabular_mdp(self):
        return None


class Declared(Unscaled):
    def reference_returns(self):
        return ReferenceValues(random=0.0, optimal=1.0)


class WrongPolicy(Unscaled):
    def optimal_policy(self):
        return "greedy"


def references_rule(env_class: type) -> None:
    env = env_class()
    env.name = env_class.__name__.lower()
    {check.rule: check for check in environment_checks(env)}["references"]()


def test_an_environment_without_an_exact_mdp_must_fix_the_score():
    with pytest.raises(AssertionError) as caught:
        references_rule(Unscaled)
    assert str(caught.value) == ("environment 'unscaled': without tabular_mdp() it must give optimal_policy() "
                                 "or reference_returns() (the score's 100 is otherwise unknown)")
    with pytest.raises(AssertionError, match="optimal_policy\\(\\) returned str, not a pbrl_bench.Policy"):
        references_rule(WrongPolicy)
    references_rule(Declared)
    references_rule(StarMDP)  # tabular: exact DP gives both
