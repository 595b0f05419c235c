"""Contract checks of a policy-learner factory, chosen by the models it declares it accepts."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import CAPABILITIES, BoxModel, EnumerableModel, FactoredModel, LearnedModel
from pbrl_bench.api.objective import Objective, TrueReward
from pbrl_bench.api.policy import Policy, TabularPolicy
from pbrl_bench.api.tabular import TabularMDP
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench.experiment.evaluation import evaluate, reference_values
from pbrl_bench.experiment.families import model_spec
from pbrl_bench.mdp.tabular import policy_value
from pbrl_bench.models.enumerable import EnumerableTableModel
from pbrl_bench.testing import toy
from pbrl_bench.testing.base import (
    Check,
    chain,
    concrete_variant,
    constructor_rule,
    fail,
    once,
    plugin_name,
    require,
    run_all,
)

KINDS: dict[str, type] = {"enumerable": EnumerableModel, "factored": FactoredModel, "box": BoxModel}
"""The capabilities the learner checks build a small model of, by the name their rules carry."""


def _true_model(env: Environment, mdp: TabularMDP) -> EnumerableTableModel:
    """The true MDP as an enumerable learned model (u_T = 0)."""
    spec = model_spec(env)
    return EnumerableTableModel(np.asarray(mdp.P), np.asarray(mdp.init), mdp.terminal_mask,
                      np.zeros((mdp.n_states, mdp.n_actions)), env.horizon, spec.featurize, spec.feature_of)


def _enumerable_environment(env_name: str | None) -> tuple[Environment, TabularMDP]:
    env = registry.environment(env_name) if env_name else chain()
    mdp = env.tabular_mdp()
    require(mdp is not None, f"the learner checks need an enumerable environment; {env.name!r} is not")
    assert mdp is not None
    return env, mdp


def _case(kind: str, env_name: str | None) -> tuple[LearnedModel, Objective, np.ndarray, gym.Space]:
    """(model, objective paying the true reward, observations (N, ...) to act on, action space) of
    the small model of capability ``kind``: a count model of the enumerable environment's data
    (``transition_coef`` -0.5), :class:`~pbrl_bench.testing.toy.FactoredChain` or
    :class:`~pbrl_bench.testing.toy.BoxLine`."""
    if kind == "enumerable":
        env, mdp = _enumerable_environment(env_name)
        offline = episodes_to_trajectories(env.generate_episodes(concrete_variant(env), seed=0), env.horizon)
        table: EnumerableTableModel = toy.CountsFamily().fit(offline, model_spec(env), seed=0)
        objective = table.objective(base=TrueReward(step=lambda o, a, n, t: env.reward(o, a, n), table=mdp.R),
                                    transition_coef=-0.5)
        return table, objective, np.arange(mdp.n_states), env.action_space
    if kind == "factored":
        factored = toy.FactoredChain()
        objective = factored.objective(base=TrueReward(step=lambda o, a, n, t: np.asarray(o, float)[:, 0]))
        return factored, objective, np.arange(toy.CHAIN_STATES)[:, None], gym.spaces.Discrete(toy.CHAIN_ACTIONS)
    line = toy.BoxLine()
    objective = line.objective(base=TrueReward(step=lambda o, a, n, t: np.asarray(n, float)[:, 0]))
    return line, objective, line.start_states(8, np.random.default_rng(0)), line.action_space


def learner_checks(
    factory: Callable[..., PolicyLearner],
    env_name: str | None = None,
    params: dict[str, Any] | None = None,
    tolerance: float = 0.0,
) -> Iterator[Check]:
    """The rules of a policy-learner factory, built as ``factory(**params)``; for each capability of
    :data:`KINDS` its ``supported_models`` accept, a small model of it: a count model of the
    enumerable environment's data (the toy chain, or the installed ``env_name``), the chain as a
    one-factor :class:`~pbrl_bench.FactoredModel`, or a point on a line as a
    :class:`~pbrl_bench.BoxModel`.

    ``supported-models``: a non-empty tuple of the capability protocols of
    :mod:`pbrl_bench.api.model`. ``policy-<kind>``: ``optimize`` returns a
    :class:`~pbrl_bench.Policy`, accepts it back as ``warm_start``, and its actions on a batch of
    the model's observations, at each decision, lie in the action space. ``seeded-<kind>``: two fresh learners
    optimizing with one seed act alike on that batch (the harness promises reproducible trials).
    ``refuses``: ``optimize`` in the first of those models the learner does not accept raises a
    one-line :class:`~pbrl_bench.PbrlBenchError`. ``optimal`` (when it accepts enumerable models):
    given the *true* MDP as the model and the true reward as the objective, the policy scores at
    least ``100 - tolerance`` (``random`` = 0, ``pi-star`` = 100) in the true environment: exact
    learners keep ``tolerance=0`` and must attain backward induction's value (to 1e-9);
    approximate ones pass the slack they can promise. A :class:`~pbrl_bench.TabularPolicy` is
    valued exactly, any other policy by Monte Carlo (2000 episodes, three standard errors of
    slack); the rule returns the score. ``constructor``: ``factory(**params)`` keeps its
    ``__init__`` parameters as same-named attributes.
    """
    name = plugin_name(factory)
    label = f"learner {name!r}"
    models = getattr(factory, "supported_models", ())
    cases = {kind: once(functools.partial(_case, kind, env_name)) for kind in KINDS}
    probes = cases if env_name is None else {kind: once(functools.partial(_case, kind, None)) for kind in KINDS}

    def accepts(kind: str) -> bool:  # on the toy chain's models, so that listing the rules stays cheap
        return any(isinstance(probes[kind]()[0], m) for m in models if isinstance(m, type))

    def supported() -> None:
        require(isinstance(models, tuple) and models and all(m in CAPABILITIES for m in models),
                f"{label}: supported_models must be a non-empty tuple of {[c.__name__ for c in CAPABILITIES]}, "
                f"got {models!r}")

    def optimized(kind: str) -> Callable[[], Policy]:
        def run() -> Policy:
            model, objective, _, _ = cases[kind]()
            policy = factory(**(params or {})).optimize(model, objective, seed=0)
            require(isinstance(policy, Policy), f"{label}: optimize() in the {kind} model returned "
                    f"{type(policy).__name__}, not a pbrl_bench.Policy")
            return policy
        return run

    def acts(kind: str, policy: Policy) -> np.ndarray:
        """(H, N, ...) actions at each decision t on the case's observations (N, ...)."""
        model, _, obs, space = cases[kind]()
        every = []
        for t in range(model.horizon):
            actions = np.asarray(policy.act(obs, t, np.random.default_rng(t)))
            require(len(actions) == len(obs) and all(space.contains(np.asarray(a, space.dtype)) for a in actions),
                    f"{label}: in the {kind} model the policy's act() at t={t} on {len(obs)} observations gave "
                    f"{actions.tolist()!r}, not {len(obs)} actions of {space}")
            every.append(actions)
        return np.stack(every)

    def policy_rule(kind: str, first: Callable[[], Policy]) -> Callable[[], None]:
        def run() -> None:
            model, objective, _, _ = cases[kind]()
            acts(kind, first())
            again = factory(**(params or {})).optimize(model, objective, warm_start=first(), seed=1)
            require(isinstance(again, Policy), f"{label}: optimize(warm_start=...) in the {kind} model returned "
                    f"{type(again).__name__}, not a pbrl_bench.Policy")
            acts(kind, again)
        return run

    def seeded(kind: str) -> Callable[[], None]:
        def run() -> None:  # two fresh runs: a warm start may continue the first policy's agent in place
            first, second = (optimized(kind)() for _ in range(2))
            require(np.array_equal(acts(kind, first), acts(kind, second)),
                    f"{label}: two runs of optimize(seed=0) in the {kind} model act differently; draw "
                    "randomness from the seed only")
        return run

    def refuses() -> None:
        kind = next(k for k in KINDS if not accepts(k))
        model, objective, _, _ = cases[kind]()
        try:
            factory(**(params or {})).optimize(model, objective, seed=0)
        except PbrlBenchError as exc:
            require("\n" not in str(exc), f"{label}: the error refusing a {kind} model is not one line: {exc!r}")
            return
        except Exception as exc:
            raise fail(f"{label}: optimize() in a {kind} model, which supported_models {models} excludes, raised "
                       f"{type(exc).__name__}, not a one-line PbrlBenchError (PolicyLearner.check_model)") from exc
        raise fail(f"{label}: optimize() accepted a {kind} model, which supported_models {models} excludes")

    def optimal() -> float:
        env, mdp = _enumerable_environment(env_name)
        policy = factory(**(params or {})).optimize(_true_model(env, mdp), Objective(table=mdp.expected_reward()),
                                                    seed=0)
        require(isinstance(policy, Policy), f"{label}: optimize() returned {type(policy).__name__}, "
                "not a pbrl_bench.Policy")
        refs = reference_values(env)
        if isinstance(policy, TabularPolicy):
            value, slack = policy_value(mdp, policy.probs), 1e-9 * max(1.0, abs(refs.optimal))
        else:
            result = evaluate(env, policy, np.random.default_rng(0), episodes=2000)
            value, slack = result.value, 3 * result.stderr
        score = refs.score(value)
        needed = 100.0 - tolerance - 100.0 * slack / (refs.optimal - refs.random)
        require(score >= needed,
                f"{label}: in the true {env.name} MDP with the true reward the policy is worth "
                f"{value:.6g} (score {score:.1f}), the optimum is {refs.optimal:.6g} "
                f"(score 100; tolerance {tolerance:g})")
        return score

    yield Check(name, "supported-models", supported)
    accepted = [kind for kind in KINDS if accepts(kind)]
    for kind in accepted:
        first = once(optimized(kind))
        yield Check(name, f"policy-{kind}", policy_rule(kind, first))
        yield Check(name, f"seeded-{kind}", seeded(kind))
    if len(accepted) < len(KINDS):
        yield Check(name, "refuses", refuses)
    if "enumerable" in accepted:
        yield Check(name, "optimal", optimal)
    yield Check(name, "constructor", lambda: constructor_rule("learner", factory, params))


def check_learner(factory: Callable[..., PolicyLearner], env_name: str | None = None,
                  params: dict[str, Any] | None = None, tolerance: float = 0.0) -> float | None:
    """Run every :func:`learner_checks` rule; returns the score of the ``optimal`` rule (None for a
    learner of no enumerable model)."""
    return run_all(learner_checks(factory, env_name, params, tolerance)).get("optimal")
