"""Every installed plugin passes the contract checks of ``pbrl_bench.testing``, and the
checks themselves reject plugins that break the contract."""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import Labeller, PolicyLearner, TabularPolicy
from pbrl_bench.testing import (
    check_environment,
    check_labeller,
    check_learner,
    check_model,
    check_strategy,
    check_suite,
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
    assert {"tabular-dp", "sb3-ppo", "factored-dp", "sb3-sac", "td3-bc"} <= set(LEARNERS)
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
APPROXIMATE = {"sb3-ppo": dict(params={"total_timesteps": 4000, "warm_timesteps": 256},
                               tolerance=20.0)}


FACTORED_ONLY = {"factored-dp"}  # checked in the true MiniGrid model by test_minigrid
BOX_ONLY = {"sb3-sac", "td3-bc"}  # checked in a learned HalfCheetah model by test_sac, test_td3_bc


def learner_cases():
    for name in sorted(set(LEARNERS) - FACTORED_ONLY - BOX_ONLY):
        if name not in APPROXIMATE:
            yield from (pytest.param(name, env, {}, id=f"{name}-{env}")
                        for env in ("star-mdp", "gridworld"))
            continue
        yield pytest.param(name, "star-mdp", APPROXIMATE[name], id=f"{name}-star-mdp")
        slow = dict(tolerance=50.0)
        yield pytest.param(name, "gridworld", slow, id=f"{name}-gridworld",
                           marks=pytest.mark.heavy)


@pytest.mark.parametrize("name, env_name, settings", list(learner_cases()))
def test_learner_contract(name, env_name, settings):
    score = check_learner(LEARNERS[name], env_name=env_name, **settings)
    if not settings:
        assert score == pytest.approx(100.0)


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
    def optimize(self, model, objective, warm_start=None, seed=0):
        return TabularPolicy.uniform(model.horizon, model.n_states, model.n_actions)


class ArrayLearner(PolicyLearner):
    def optimize(self, model, objective, warm_start=None, seed=0):
        return np.zeros((model.horizon, model.n_states), int)


def test_check_learner_rejects_a_suboptimal_learner():
    with pytest.raises(AssertionError, match="the optimum is"):
        check_learner(UniformLearner)


def test_check_learner_rejects_a_non_policy():
    with pytest.raises(AssertionError, match="not a pbrl_bench.Policy"):
        check_learner(ArrayLearner)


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


@pytest.mark.parametrize("name", ["counts", "linear", "mlp"])
def test_tabular_model_family_contract(name):
    check_model(functools.partial(MODELS[name], steps=60, refit_steps=10))


@pytest.mark.heavy
def test_factored_model_family_contract():
    check_model(functools.partial(MODELS["factored"], steps=200, refit_steps=20),
                pbrl_bench.environments()["minigrid-fourrooms"])


def test_check_model_rejects_a_family_for_other_spaces():
    with pytest.raises(AssertionError, match="observation_spaces .* excludes the check's Discrete"):
        check_model(functools.partial(MODELS["factored"], steps=5))
