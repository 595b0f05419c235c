"""Every installed plugin passes the contract checks of ``pbrl_bench.testing``, and the
checks themselves reject plugins that break the contract."""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import EnumerableModel, Labeller, PbrlBenchError, PolicyLearner, TabularPolicy
from pbrl_bench.testing import (
    check_environment,
    check_labeller,
    check_learner,
    check_model,
    check_strategy,
    check_suite,
    environment_checks,
    learner_checks,
    model_checks,
    strategy_checks,
    toy,
)

ENVIRONMENTS = pbrl_bench.environments()
STRATEGIES = pbrl_bench.strategies()
LABELLERS = pbrl_bench.labellers()
LEARNERS = pbrl_bench.learners()
SUITES = pbrl_bench.suites()


def test_first_party_plugins_are_registered():
    assert {"star-mdp", "gridworld", "sepsis", "minigrid-fourrooms", "halfcheetah"} <= set(ENVIRONMENTS)
    assert {"oprl-uniform", "oprl-uncertainty", "sim-oprl", "pbop"} <= set(STRATEGIES)
    assert {"bradley-terry", "deterministic"} <= set(LABELLERS)
    assert {"tabular-dp", "sb3-ppo", "factored-dp", "sb3-sac", "td3-bc", "filtered-bc"} <= set(LEARNERS)
    assert {"smoke", "paper-tabular", "paper-sepsis", "paper-minigrid", "paper-halfcheetah"} <= set(SUITES)


# Environments whose full-size datasets take minutes to generate: checked here on a small
# instance, and at full size only with ``-m heavy``.
SMALL = {"halfcheetah": {"dataset_steps": 2000}}


def environment_cases():
    for name in sorted(ENVIRONMENTS):
        if name in SMALL:
            yield pytest.param(name, SMALL[name], id=f"{name}-small")
        yield pytest.param(name, {}, id=name, marks=[pytest.mark.heavy] if name in SMALL else [])


@pytest.mark.parametrize("name, params", list(environment_cases()))
def test_environment_contract(name, params):
    env = ENVIRONMENTS[name]
    if params:
        env = type(env)(**params)
        env.name = name
    check_environment(env)


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_strategy_contract(name):
    curve = check_strategy(STRATEGIES[name])
    assert curve["n_prefs"].tolist() == [0, 3, 6, 8]


@pytest.mark.parametrize("name", sorted(n for n, f in LABELLERS.items() if not getattr(f, "interactive", False)))
def test_labeller_contract(name):  # a person's labeller (interactive) has its own tests
    check_labeller(LABELLERS[name])


# Approximate learners: the settings their fast contract check runs with and the score
# slack they promise; on Gridworld they need their default (expensive) training, so slow.
# Learners of no enumerable model are checked in the toy factored and Box models only.
FAST = {"sb3-ppo": dict(params={"total_timesteps": 4000, "warm_timesteps": 256}, tolerance=20.0),
        "sb3-sac": dict(params={"steps": 200, "warm_steps": 50, "n_envs": 8, "learning_starts": 50,
                                "batch_size": 64}),
        "td3-bc": dict(params={"steps": 100, "warm_steps": 10, "batch_size": 64, "hidden": (32, 32)}),
        "filtered-bc": dict(params={"steps": 100, "warm_steps": 10, "batch_size": 16, "hidden": (32, 32)})}
NOT_ENUMERABLE = {"factored-dp", "sb3-sac", "td3-bc", "filtered-bc"}


def learner_cases():
    for name in sorted(LEARNERS):
        if name in NOT_ENUMERABLE:
            yield pytest.param(name, None, FAST.get(name, {}), id=name)
            continue
        if name not in FAST:
            yield from (pytest.param(name, env, {}, id=f"{name}-{env}")
                        for env in ("star-mdp", "gridworld"))
            continue
        yield pytest.param(name, "star-mdp", FAST[name], id=f"{name}-star-mdp")
        slow = dict(tolerance=50.0)
        yield pytest.param(name, "gridworld", slow, id=f"{name}-gridworld",
                           marks=pytest.mark.heavy)


@pytest.mark.parametrize("name, env_name, settings", list(learner_cases()))
def test_learner_contract(name, env_name, settings):
    score = check_learner(LEARNERS[name], env_name=env_name, **settings)
    if name in NOT_ENUMERABLE:
        assert score is None
    elif not settings:
        assert score == pytest.approx(100.0)


def test_every_learner_is_checked_in_each_model_it_accepts():
    rules = {name: {c.rule for c in learner_checks(LEARNERS[name])} for name in LEARNERS}
    assert {"policy-enumerable", "optimal"} <= rules["tabular-dp"] and "policy-box" not in rules["tabular-dp"]
    assert {"policy-enumerable", "policy-factored", "seeded-factored"} <= rules["sb3-ppo"]
    assert {"policy-factored", "refuses"} <= rules["factored-dp"] and "optimal" not in rules["factored-dp"]
    assert {"policy-box", "seeded-box", "refuses"} <= rules["sb3-sac"] & rules["td3-bc"] & rules["filtered-bc"]


@pytest.mark.parametrize("name", sorted(SUITES))
def test_suite_contract(name):
    trials = check_suite(SUITES[name])
    assert {t.kind for t in trials} == {"elicitation", "references"}


# --------------------------------------------------------------- the checks can fail

Uniform = STRATEGIES["oprl-uniform"]


class TooFewPairs(Uniform):
    def select(self, context, n_pairs):
        pairs = super().select(context, n_pairs)
        return pbrl_bench.PreferencePairs(pairs.first.take([0]), pairs.second.take([0]))


class ReturnsNone(Uniform):
    def select(self, context, n_pairs):
        return None


class OnlineNotBool(Uniform):
    online = "no"


class RaisesInSelect(Uniform):
    def select(self, context, n_pairs):
        raise RuntimeError("boom in select")


class GlobalRandom(Uniform):
    """Draws from an unseeded generator instead of ``context.rng``."""

    def select(self, context, n_pairs):
        rng = np.random.default_rng()
        index = np.stack([rng.choice(len(context.offline), 2, replace=False)
                          for _ in range(n_pairs)])
        return pbrl_bench.PreferencePairs(context.offline.take(index[:, 0]),
                                          context.offline.take(index[:, 1]))


def test_check_strategy_rejects_a_strategy_not_using_context_rng():
    with pytest.raises(AssertionError, match="asked different queries"):
        check_strategy(GlobalRandom, env_name="gridworld")


def test_check_strategy_rejects_wrong_number_of_pairs():
    with pytest.raises(AssertionError, match=r"returned 1 pairs, expected exactly 3"):
        check_strategy(TooFewPairs)


def test_check_strategy_rejects_non_pairs():
    with pytest.raises(AssertionError, match=r"returned NoneType, expected PreferencePairs"):
        check_strategy(ReturnsNone)


def test_check_strategy_rejects_non_bool_online():
    with pytest.raises(AssertionError, match="online must be a bool"):
        check_strategy(OnlineNotBool)


def test_check_strategy_reports_a_raising_strategy():
    with pytest.raises(AssertionError, match="RuntimeError: boom in select"):
        check_strategy(RaisesInSelect)


def test_check_strategy_leaves_the_registry_as_it_was():
    before = set(pbrl_bench.strategies())
    check_strategy(Uniform, budget=2, batch_size=2)
    with pytest.raises(AssertionError):
        check_strategy(TooFewPairs)
    assert set(pbrl_bench.strategies()) == before


class Contrarian(Labeller):
    def label(self, pairs, returns, rng):
        return (returns[:, 0] < returns[:, 1]).astype(int)


class GlobalCoin(Labeller):
    def label(self, pairs, returns, rng):
        return np.random.default_rng().integers(0, 2, len(returns))


class Column(Labeller):
    def label(self, pairs, returns, rng):
        return (returns[:, :1] > returns[:, 1:]).astype(int)


class Scores(Labeller):
    def label(self, pairs, returns, rng):
        return returns[:, 0] - returns[:, 1]


@pytest.mark.parametrize(
    "labeller, message",
    [
        (Contrarian, "preferred the higher return"),
        (GlobalCoin, "not deterministic"),
        (Column, "has shape"),
        (Scores, "outside"),
    ],
)
def test_check_labeller_rejects(labeller, message):
    with pytest.raises(AssertionError, match=message):
        check_labeller(labeller)


class UniformLearner(PolicyLearner):
    supported_models = (EnumerableModel,)

    def optimize(self, model, objective, warm_start=None, seed=0):
        self.check_model(model)
        return TabularPolicy.uniform(model.horizon, model.n_states, model.n_actions)


class ArrayLearner(UniformLearner):
    def optimize(self, model, objective, warm_start=None, seed=0):
        return np.zeros((model.horizon, model.n_states), int)


Exact = LEARNERS["tabular-dp"]


class Unchecked(Exact):
    """Plans without ``check_model``: a Box model fails inside, not in one line."""

    def optimize(self, model, objective, warm_start=None, seed=0):
        return TabularPolicy(model.as_mdp(objective).P[None].mean(axis=-1))


class Unseeded(Exact):
    """Acts from an unseeded generator."""

    def optimize(self, model, objective, warm_start=None, seed=0):
        policy = super().optimize(model, objective, warm_start, seed)
        noise = np.random.default_rng().random(policy.probs.shape)
        return TabularPolicy(noise / noise.sum(axis=-1, keepdims=True))


class OutOfSpace(Exact):
    def optimize(self, model, objective, warm_start=None, seed=0):
        self.check_model(model)

        class Far(pbrl_bench.Policy):
            def act(self, obs, t, rng):
                return np.full(len(obs), 7)

        return Far()


class DropsItsSteps(Exact):
    def __init__(self, steps: int = 10):
        self.budget = steps


def test_check_learner_rejects_a_suboptimal_learner():
    with pytest.raises(AssertionError, match="the optimum is"):
        check_learner(UniformLearner)


def test_check_learner_rejects_a_non_policy():
    with pytest.raises(AssertionError, match="not a pbrl_bench.Policy"):
        check_learner(ArrayLearner)


@pytest.mark.parametrize("learner, rule, message", [
    (Unchecked, "refuses", r"in a factored model, .* raised AttributeError, not a one-line PbrlBenchError"),
    (Unseeded, "seeded-enumerable", "act differently"),
    (OutOfSpace, "policy-enumerable", "not 4 actions of Discrete"),
    (DropsItsSteps, "constructor", "takes 'steps' but does not keep it as self.steps"),
])
def test_learner_checks_reject(learner, rule, message):
    checks = {c.rule: c for c in learner_checks(learner)}
    checks["supported-models"]()
    with pytest.raises(AssertionError, match=message):
        checks[rule]()


def test_a_first_party_learner_refuses_other_models_in_one_line():
    sac = {c.rule: c for c in learner_checks(LEARNERS["sb3-sac"])}
    sac["refuses"]()  # a tabular model
    with pytest.raises(PbrlBenchError, match="accepts BoxModel"):
        LEARNERS["sb3-sac"]().optimize(toy.FactoredChain(), pbrl_bench.Objective(fn=len))


StarMDP = type(ENVIRONMENTS["star-mdp"])


class LeakyP(StarMDP):
    def build_mdp(self):
        mdp = super().build_mdp()
        return replace(mdp, P=mdp.P * 0.9)


class ZeroHorizon(StarMDP):
    horizon = 0


class MemoryInGiB(StarMDP):
    trial_memory_mb = 0.5


class FlatFeatures(StarMDP):
    def features(self, obs, actions, next_obs):
        return np.asarray(obs, dtype=np.float32)


class WrongHorizonMDP(StarMDP):
    def build_mdp(self):
        return replace(super().build_mdp(), horizon=3)


class NoisyEpisodes(StarMDP):
    def generate_episodes(self, variant, seed):
        return super().generate_episodes(variant, int(np.random.default_rng().integers(1000)))


class BoundFeatures(StarMDP):
    """Hands out its own bound method: the featurizer would carry the environment along."""

    def featurizer(self):
        return self.features


class LambdaFeatures(StarMDP):
    def featurizer(self):
        return lambda obs, actions, next_obs: self.features(obs, actions, next_obs)


class StandStill(StarMDP):
    def vector_step(self):
        return lambda obs, actions: (np.asarray(obs), np.zeros(len(obs), bool))


@pytest.mark.parametrize(
    "env, message",
    [
        (StandStill, "vector_step\\(\\) moved"),
        (LeakyP, "rows must be distributions"),
        (ZeroHorizon, "horizon must be a positive int"),
        (MemoryInGiB, "trial_memory_mb must be a positive int"),
        (FlatFeatures, "features"),
        (WrongHorizonMDP, "horizon=3 differs"),
        (NoisyEpisodes, "not deterministic"),
        (BoundFeatures, "the featurizer is defined in .*test_contracts, which a sealed worker may not"),
        (LambdaFeatures, "sealed mode: the featurizer cannot be sent to a worker"),
    ],
)
def test_check_environment_rejects(env, message):
    with pytest.raises(AssertionError, match=message):
        check_environment(env())


def test_check_suite_rejects_unknown_names(tmp_path: Path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nstrategies: [sim-oprll]\nexperiments:\n  - env: star-mdp\n"
                    "    budget: 4\n")
    with pytest.raises(AssertionError, match=r"bad\.yaml.*sim-oprll.*did you mean: sim-oprl"):
        check_suite(path)


def test_check_suite_rejects_bad_strategy_params(tmp_path: Path):
    path = tmp_path / "params.yaml"
    path.write_text("name: params\nstrategies: [oprl-uniform]\nstrategy_params: {nonsense: 1}\n"
                    "experiments:\n  - env: star-mdp\n    budget: 4\n")
    with pytest.raises(AssertionError, match=r"params\.yaml.*oprl-uniform.*nonsense"):
        check_suite(path)


def test_the_example_third_party_strategy_passes(monkeypatch):
    example = Path(__file__).resolve().parents[1] / "examples" / "diverse-pairs-strategy"
    monkeypatch.syspath_prepend(str(example))
    from pbrl_bench_example_strategy import DiversePairs, pbrl_bench_strategies

    assert pbrl_bench_strategies() == {"example/diverse-pairs": DiversePairs}
    check_strategy(DiversePairs)
    check_strategy(DiversePairs, env_name="gridworld", budget=5)


MODELS = pbrl_bench.model_families()


def test_first_party_featurizers_survive_pickling():
    for env in ENVIRONMENTS.values():
        checks = {c.rule: c for c in environment_checks(env)}
        checks["featurizer"]()


# Model families with the settings their check runs with, each on data of the spaces it declares:
# the toy chain (Discrete), MiniGrid (MultiDiscrete) or a small HalfCheetah (Box).
FAMILIES = {"counts": dict(steps=60, refit_steps=10), "linear": dict(steps=60, refit_steps=10),
            "mlp": dict(steps=60, refit_steps=10), "factored": dict(steps=200, refit_steps=20),
            "gaussian": dict(hidden=(32, 32), steps=50, refit_steps=5)}
SLOW_FAMILIES = {"factored"}


def family_environment(name):
    """None (the toy chain) where the family models Discrete spaces, else the first first-party
    environment of spaces it declares (HalfCheetah on 2000 steps)."""
    family = MODELS[name]
    if family.unsupported(gym.spaces.Discrete(4), gym.spaces.Discrete(2)) is None:
        return None
    for env_name, params in (("minigrid-fourrooms", {}), ("halfcheetah", {"dataset_steps": 2000})):
        env = ENVIRONMENTS[env_name]
        if family.unsupported(env.observation_space, env.action_space) is None:
            env = type(env)(**params) if params else env
            env.name = env_name
            return env
    raise AssertionError(f"no first-party environment for model family {name!r}")


def test_every_first_party_model_family_has_settings():
    assert set(FAMILIES) == set(MODELS)


@pytest.mark.parametrize("name", [pytest.param(n, marks=[pytest.mark.heavy] if n in SLOW_FAMILIES else [])
                                  for n in sorted(MODELS)])
def test_model_family_contract(name):
    check_model(functools.partial(MODELS[name], **FAMILIES[name]), family_environment(name))


def test_check_model_rejects_a_family_for_other_spaces():
    with pytest.raises(AssertionError, match="observation_spaces .* excludes the check's Discrete"):
        check_model(functools.partial(MODELS["factored"], steps=5))


Counts = toy.CountsFamily


class ForgetsItsSteps(Counts):
    def __init__(self, steps: int = 3):
        self.n = steps


def test_check_model_rejects_a_family_dropping_a_parameter():
    checks = {c.rule: c for c in model_checks(ForgetsItsSteps)}
    with pytest.raises(AssertionError, match="takes 'steps' but does not keep it as self.steps"):
        checks["constructor"]()


class KeepsAnother(Uniform):
    def __init__(self, pool: int = 4):
        self.pool = pool * 2


def test_check_strategy_constructor_rule_compares_the_value_passed():
    checks = {c.rule: c for c in strategy_checks(functools.partial(KeepsAnother, pool=3))}
    with pytest.raises(AssertionError, match=r"was given pool=3 but keeps self.pool=6"):
        checks["constructor"]()
