"""Contract checks a plugin author runs on a plugin (as scikit-learn's ``check_estimator``).

Every rule of a plugin kind's contract is one :class:`Check`; ``*_checks(plugin)``
yields them and ``check_*(plugin)`` runs them all, raising
:class:`AssertionError` with a one-line message naming the broken rule. In a
pytest suite, :func:`parametrize_with_checks` makes each check its own test::

    from pbrl_bench.testing import check_strategy, parametrize_with_checks, strategy_checks

    def test_my_strategy():
        check_strategy(MyStrategy)

    @parametrize_with_checks(strategy_checks(MyStrategy))
    def test_my_strategy_rule(check):
        check()

Strategy and learner checks run against the toy plugins of
:mod:`pbrl_bench.testing.toy` (a 4-state chain, a count model, an exact
planner), handed to :func:`pbrl_bench.run_trial` as plugin objects: no check
depends on which other plugins are installed, and none modifies the registry.
Pass ``env_name`` to check a strategy on an installed environment instead.
The checks are fast (seconds each on a laptop CPU) and need no Ray.
"""

from __future__ import annotations

import copy
import math
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.labeller import Labeller, Queries
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.objective import Objective, TrueReward
from pbrl_bench.api.policy import Policy, TabularPolicy
from pbrl_bench.api.strategy import ElicitationContext, OnlineContext
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import check_variant, episodes_to_trajectories
from pbrl_bench.experiment.evaluation import evaluate, reference_values
from pbrl_bench.experiment.loop import model_spec, run_trial
from pbrl_bench.mdp.tabular import TabularMDP, policy_value
from pbrl_bench.models.enumerable import TableModel
from pbrl_bench.testing import toy

__all__ = [
    "Check", "check_environment", "check_labeller", "check_learner", "check_model", "check_strategy",
    "check_suite", "environment_checks", "labeller_checks", "learner_checks", "model_checks",
    "parametrize_with_checks", "strategy_checks", "suite_checks",
]

FEATURE_OF = ("state-action", "next-state")


def _fail(message: str) -> AssertionError:
    return AssertionError(message)


def _require(condition: Any, message: str) -> None:
    if not condition:
        raise _fail(message)


@dataclass(frozen=True)
class Check:
    """One rule of a plugin's contract: ``check()`` returns normally or raises ``AssertionError``.

    plugin: what is checked (for test ids); rule: the rule's short name.
    """

    plugin: str
    rule: str
    run: Callable[[], Any]

    def __call__(self) -> Any:
        return self.run()

    @property
    def id(self) -> str:
        return f"{self.plugin}::{self.rule}"


def _run_all(checks: Iterable[Check]) -> dict[str, Any]:
    """Run every check in order; ``{rule: what it returned}``."""
    return {check.rule: check() for check in checks}


def parametrize_with_checks(checks: Iterable[Check]) -> Any:
    """``pytest.mark.parametrize("check", checks)`` with each check's ``id``: one test per rule."""
    import pytest

    checks = list(checks)
    return pytest.mark.parametrize("check", checks, ids=[check.id for check in checks])


def _once(fn: Callable[[], Any]) -> Callable[[], Any]:
    """``fn`` run at most once (checks of one plugin share an expensive run)."""
    cache: list[Any] = []

    def run() -> Any:
        if not cache:
            cache.append(fn())
        return cache[0]

    return run


# --------------------------------------------------------------------------- environments


def environment_checks(env: Environment) -> Iterator[Check]:
    """The rules of an :class:`~pbrl_bench.Environment` instance.

    ``attributes``: the class attributes. ``make``: ``make_for_models()`` (``make()``
    reduced to ``observation_key``) is a ``gymnasium.Env`` with the plugin's spaces
    that replays exactly for a reset seed and a fixed action sequence. ``features``:
    the shapes of ``features`` ``(N, H, F)`` and ``reward`` ``(N, H)`` on batched
    inputs. ``episodes``: ``generate_episodes`` is deterministic for a seed and its
    episodes have ``len(observations) == len(actions) + 1 <= horizon + 1``. ``picture``:
    ``render_trajectory`` of an episode, whole and cut to one decision, is non-empty HTML
    text with no script.
    ``tabular-mdp`` (when ``tabular_mdp()`` is not ``None``): the exact MDP is a proper
    distribution consistent with the spaces, the horizon, ``r_max`` and the rewards
    the true environment pays along the episodes. ``vector-step`` (when ``vector_step()``
    is not ``None``): it moves episodes of seeded random actions exactly as
    ``make_for_models()`` does, and ends them where it does.
    """
    label = f"environment {getattr(env, 'name', '') or type(env).__name__!r}"
    name = getattr(env, "name", "") or type(env).__name__
    episodes = _once(lambda: _check_env_episodes(env, label))
    yield Check(name, "attributes", lambda: _check_env_attributes(env, label))
    yield Check(name, "make", lambda: _check_env_make(env, label))
    yield Check(name, "features", lambda: _check_env_features(env, label))
    yield Check(name, "episodes", episodes)
    yield Check(name, "picture", lambda: _check_env_picture(env, label, episodes()))
    if env.tabular_mdp() is not None:
        mdp = env.tabular_mdp()
        assert mdp is not None
        yield Check(name, "tabular-mdp", lambda: _check_tabular_mdp(env, mdp, label, episodes()))
    if env.vector_step() is not None:
        yield Check(name, "vector-step", lambda: _check_vector_step(env, label))


def check_environment(env: Environment) -> None:
    """Run every :func:`environment_checks` rule."""
    _run_all(environment_checks(env))


def _check_env_attributes(env: Environment, label: str) -> None:
    for attr in ("horizon", "r_max", "feature_dim", "feature_of", "dataset_variants"):
        _require(hasattr(env, attr), f"{label}: missing class attribute {attr!r}")
    for attr in ("horizon", "feature_dim"):
        value = getattr(env, attr)
        _require(
            isinstance(value, int) and not isinstance(value, bool) and value > 0,
            f"{label}: {attr} must be a positive int, got {value!r}",
        )
    _require(
        isinstance(env.r_max, Real) and math.isfinite(env.r_max) and env.r_max > 0,
        f"{label}: r_max must be a finite number > 0, got {env.r_max!r}",
    )
    memory = env.trial_memory_mb
    _require(
        memory is None or isinstance(memory, int) and not isinstance(memory, bool) and memory > 0,
        f"{label}: trial_memory_mb must be a positive int (MiB) or None, got {memory!r}",
    )
    _require(
        env.feature_of in FEATURE_OF,
        f"{label}: feature_of must be one of {FEATURE_OF}, got {env.feature_of!r}",
    )
    variants = env.dataset_variants
    _require(
        isinstance(variants, (tuple, list))
        and len(variants) > 0
        and all(isinstance(v, str) for v in variants),
        f"{label}: dataset_variants must be a non-empty tuple of str, got {variants!r}",
    )
    _require(
        isinstance(env.observation_space, gym.Space) and isinstance(env.action_space, gym.Space),
        f"{label}: observation_space and action_space must be gymnasium spaces",
    )


def _replay(gym_env: gym.Env, action_space: gym.Space, horizon: int, seed: int) -> list[Any]:
    """Observations and rewards of one episode for a reset seed and seeded random actions."""
    space = copy.deepcopy(action_space)
    space.seed(seed)
    obs, _ = gym_env.reset(seed=seed)
    trace: list[Any] = [np.asarray(obs)]
    for _ in range(horizon):
        obs, reward, terminated, truncated, _ = gym_env.step(space.sample())
        trace += [np.asarray(obs), float(reward)]
        if terminated or truncated:
            break
    return trace


def _check_env_make(env: Environment, label: str) -> None:
    raw = env.make()
    _require(isinstance(raw, gym.Env), f"{label}: make() returned {type(raw).__name__}, not a gymnasium.Env")
    if env.observation_key is not None:
        _require(isinstance(raw.observation_space, gym.spaces.Dict)
                 and env.observation_key in raw.observation_space.spaces,
                 f"{label}: observation_key {env.observation_key!r} is not a key of make()'s Dict "
                 f"observation space {raw.observation_space}")
    raw.close()
    first, second = env.make_for_models(), env.make_for_models()
    try:
        _require(first.observation_space == env.observation_space,
                 f"{label}: make_for_models().observation_space {first.observation_space} differs from "
                 f"env.observation_space {env.observation_space}")
        _require(first.action_space == env.action_space,
                 f"{label}: make().action_space {first.action_space} differs from "
                 f"env.action_space {env.action_space}")
        for seed in (0, 1):
            a = _replay(first, env.action_space, env.horizon, seed)
            b = _replay(second, env.action_space, env.horizon, seed)
            _require(
                len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True)),
                f"{label}: make() is not deterministic: two episodes with reset(seed={seed}) "
                "and the same actions differ",
            )
            _require(env.observation_space.contains(a[0]),
                     f"{label}: reset() observation {a[0]!r} is outside observation_space")
    finally:
        first.close()
        second.close()


def _check_vector_step(env: Environment, label: str, seeds: range = range(8)) -> None:
    step = env.vector_step()
    assert step is not None
    gym_env = env.make_for_models()
    try:
        for seed in seeds:
            space = copy.deepcopy(env.action_space)
            space.seed(seed)
            obs, _ = gym_env.reset(seed=seed)
            for t in range(env.horizon - 1):  # the rollout itself stops an episode at the horizon
                action = space.sample()
                true_next, _, terminated, truncated, _ = gym_env.step(action)
                next_obs, ended = step(np.asarray(obs)[None], np.asarray(action)[None])
                _require(np.array_equal(next_obs[0], true_next),
                         f"{label}: vector_step() moved {obs!r} under action {action!r} to {next_obs[0]!r}; "
                         f"make_for_models() to {true_next!r} (reset seed {seed}, step {t})")
                _require(bool(ended[0]) == (terminated or truncated),
                         f"{label}: vector_step() says ended={bool(ended[0])} where make_for_models() says "
                         f"{terminated or truncated} (reset seed {seed}, step {t})")
                if terminated or truncated:
                    break
                obs = true_next
    finally:
        gym_env.close()


def _samples(space: gym.Space, shape: tuple[int, ...], seed: int) -> np.ndarray:
    space = copy.deepcopy(space)
    space.seed(seed)
    draws = np.stack([np.asarray(space.sample()) for _ in range(int(np.prod(shape)))])
    return draws.reshape(*shape, *draws.shape[1:])


def _check_env_features(env: Environment, label: str) -> None:
    n, h = 3, min(env.horizon, 7)
    obs = _samples(env.observation_space, (n, h), 0)
    actions = _samples(env.action_space, (n, h), 1)
    next_obs = _samples(env.observation_space, (n, h), 2)
    features = np.asarray(env.features(obs, actions, next_obs))
    _require(features.shape == (n, h, env.feature_dim),
             f"{label}: features() of ({n}, {h}) inputs has shape {features.shape}, "
             f"expected {(n, h, env.feature_dim)}")
    _require(np.issubdtype(features.dtype, np.floating),
             f"{label}: features() must be a float array, got dtype {features.dtype}")
    _require(np.isfinite(features).all(), f"{label}: features() returned non-finite values")
    if env.time_dependent_reward:
        rewards = np.asarray(env.reward(obs, actions, next_obs, t=np.broadcast_to(np.arange(h), (n, h))))
    else:
        rewards = np.asarray(env.reward(obs, actions, next_obs))
    _require(rewards.shape == (n, h),
             f"{label}: reward() of ({n}, {h}) inputs has shape {rewards.shape}, expected {(n, h)}")
    _require(np.isfinite(rewards).all(), f"{label}: reward() returned non-finite values")


def _concrete_variant(env: Environment) -> str:
    """The first dataset variant that is a name rather than a pattern such as ``size-*``."""
    for variant in env.dataset_variants:
        if "*" not in variant:
            return variant
    raise _fail(f"environment {env.name!r}: every dataset variant is a pattern; "
                "name at least one concrete variant")


def _check_env_episodes(env: Environment, label: str) -> list[Any]:
    variant = _concrete_variant(env)
    runs = [env.generate_episodes(variant, seed=0) for _ in range(2)]
    _require(len(runs[0]) > 0, f"{label}: generate_episodes({variant!r}, 0) returned no episodes")
    _require(len(runs[0]) == len(runs[1]),
             f"{label}: generate_episodes({variant!r}, 0) is not deterministic (episode counts)")
    key = env.observation_key
    for i, (a, b) in enumerate(zip(*runs, strict=True)):
        obs, actions = np.asarray(a.observations if key is None else a.observations[key]), np.asarray(a.actions)
        other = np.asarray(b.observations if key is None else b.observations[key])
        _require(np.array_equal(obs, other) and np.array_equal(actions, np.asarray(b.actions)),
                 f"{label}: generate_episodes({variant!r}, 0) is not deterministic "
                 f"(episode {i} differs between two calls)")
        _require(1 <= len(actions) <= env.horizon and len(obs) == len(actions) + 1,
                 f"{label}: episode {i} of {variant!r} has {len(obs)} observations and "
                 f"{len(actions)} actions; expected len(actions)+1 observations, "
                 f"1 <= len(actions) <= horizon={env.horizon}")
    return runs[0]


def _check_env_picture(env: Environment, label: str, episodes: list[Any]) -> None:
    key = env.observation_key
    episode = episodes[0]
    obs = np.asarray(episode.observations if key is None else episode.observations[key])
    actions = np.asarray(episode.actions)
    for n in (len(actions), 1):
        html = env.render_trajectory(obs[: n + 1], actions[:n])
        _require(isinstance(html, str) and html.strip(),
                 f"{label}: render_trajectory of {n} decisions returned {type(html).__name__} "
                 f"{html!r:.40}; expected non-empty HTML text")
        _require("<script" not in html.lower(), f"{label}: render_trajectory must not return a script")


def _check_tabular_mdp(env: Environment, mdp: TabularMDP, label: str, episodes: list[Any]) -> None:
    P = np.asarray(mdp.P)
    _require(P.ndim == 3 and P.shape[0] == P.shape[2],
             f"{label}: tabular_mdp().P must have shape (S, A, S), got {P.shape}")
    S, A = P.shape[:2]
    _require((P >= 0).all() and np.allclose(P.sum(axis=-1), 1.0, atol=1e-8),
             f"{label}: tabular_mdp().P rows must be distributions (>= 0, summing to 1)")
    R = np.asarray(mdp.R)
    _require(R.shape in ((S, A), (S, A, S)),
             f"{label}: tabular_mdp().R must have shape {(S, A)} or {(S, A, S)}, got {R.shape}")
    _require(np.isfinite(R).all() and np.abs(R).max() <= env.r_max * (1 + 1e-9),
             f"{label}: tabular_mdp().R must be finite with |R| <= r_max={env.r_max}")
    init = np.asarray(mdp.init)
    _require(init.shape == (S,) and (init >= 0).all() and np.isclose(init.sum(), 1.0),
             f"{label}: tabular_mdp().init must be a distribution of shape {(S,)}")
    _require(mdp.horizon == env.horizon,
             f"{label}: tabular_mdp().horizon={mdp.horizon} differs from horizon={env.horizon}")
    _require(mdp.terminal is None or np.asarray(mdp.terminal).shape == (S,),
             f"{label}: tabular_mdp().terminal must be None or of shape {(S,)}")
    for space, n, what in ((env.observation_space, S, "states"), (env.action_space, A, "actions")):
        _require(not isinstance(space, gym.spaces.Discrete) or space.n == n,
                 f"{label}: tabular_mdp() has {n} {what} but the space has {space}")
    # The exact MDP must pay what env.reward() pays along the generated episodes.
    for i, episode in enumerate(episodes[:20]):
        obs, actions = np.asarray(episode.observations), np.asarray(episode.actions)
        table = mdp.R[obs[:-1], actions] if mdp.R.ndim == 2 else mdp.R[obs[:-1], actions, obs[1:]]
        paid = np.asarray(env.reward(obs[:-1], actions, obs[1:]))
        _require(np.allclose(table, paid),
                 f"{label}: reward() along episode {i} differs from tabular_mdp().R")


# --------------------------------------------------------------------------- strategies


_RAISED = object()  # placeholder of a select() call that raised


def _recording(factory: Callable, calls: list[tuple[Any, int, Any]]) -> Callable:
    """A factory whose strategies record every ``(context, n_pairs, returned)`` of ``select``."""

    def make(**params: Any) -> Any:
        strategy = factory(**params)
        select = strategy.select

        def recorded(context: ElicitationContext, n_pairs: int) -> Any:
            calls.append((context, n_pairs, _RAISED))
            pairs = select(context, n_pairs)
            calls[-1] = (context, n_pairs, pairs)
            return pairs

        strategy.select = recorded
        return strategy

    make.online = factory.online  # type: ignore[attr-defined]
    make.__qualname__ = getattr(factory, "__qualname__", "strategy")
    return make


def _check_select_calls(label: str, online: bool, calls: list[tuple[Any, int, Any]]) -> None:
    _require(calls, f"{label}: select() was never called")
    for context, n_pairs, pairs in calls:
        if pairs is _RAISED:
            continue
        _require(isinstance(pairs, PreferencePairs),
                 f"{label}: select(context, {n_pairs}) returned {type(pairs).__name__}, "
                 "expected PreferencePairs")
        _require(len(pairs) == n_pairs,
                 f"{label}: select(context, {n_pairs}) returned {len(pairs)} pairs, "
                 f"expected exactly {n_pairs}")
        expected = OnlineContext if online else ElicitationContext
        exact = online or not isinstance(context, OnlineContext)
        _require(isinstance(context, expected) and exact,
                 f"{label}: online={online} strategy was handed a {type(context).__name__}")


def strategy_checks(
    factory: Callable,
    env_name: str | None = None,
    budget: int = 8,
    seed: int = 0,
    batch_size: int = 3,
) -> Iterator[Check]:
    """The rules of an elicitation-strategy factory (usually an ``ElicitationStrategy`` subclass).

    Two trials of ``budget`` queries with the same ``seed`` run through
    :func:`pbrl_bench.run_trial` in batches of ``batch_size`` (so the last batch is
    smaller whenever ``budget % batch_size``), on the toy chain with the toy plugins,
    or on the installed environment ``env_name`` with its default plugins.
    ``online-flag``: ``factory.online`` is a bool. ``trial-runs``: the trial finishes.
    ``select-contract``: every ``select(context, n_pairs)`` returns ``PreferencePairs``
    of exactly ``n_pairs`` and the context is an ``OnlineContext`` iff the strategy is
    online. ``curve``: non-decreasing ``n_prefs`` ending at ``budget``, finite scores,
    the right ``online`` column. ``budget``: the oracle logged ``budget`` queries.
    ``reproducible``: the two trials ask the same queries and give identical curves
    (a strategy draws its randomness from ``context.rng`` only).
    """
    label = f"strategy {getattr(factory, '__qualname__', factory)!r}"
    name = getattr(factory, "__qualname__", str(factory))
    online = getattr(factory, "online", None)

    def trials() -> list[tuple[pd.DataFrame | Exception, list[str], list[tuple[Any, int, Any]]]]:
        runs = []
        for _ in range(2):
            calls: list[tuple[Any, int, Any]] = []
            plugins: dict[str, Any] = {"strategy": _recording(factory, calls)}
            fields: dict[str, Any] = {"env": env_name}
            if env_name is None:
                plugins = toy.toy_plugins(**plugins)
                fields = {"env": toy.NAMES["environment"], "labeller": toy.NAMES["labeller"],
                          "learner": toy.NAMES["learner"], "transition_model": toy.NAMES["model"]}
            config = TrialConfig(strategy=f"check/{name}", budget=budget, seed=seed, batch_size=batch_size,
                                 **fields)
            with tempfile.TemporaryDirectory(prefix="pbrl-bench-check-") as trial_dir:
                try:
                    curve: pd.DataFrame | Exception = run_trial(config, trial_dir=trial_dir, plugins=plugins)
                except Exception as exc:  # reported by the trial-runs rule
                    curve = exc
                queries = (Path(trial_dir) / "queries.jsonl").read_text().splitlines() \
                    if (Path(trial_dir) / "queries.jsonl").exists() else []
            runs.append((curve, queries, calls))
        return runs

    runs = _once(trials)
    where = env_name or toy.NAMES["environment"]

    def online_flag() -> None:
        _require(isinstance(online, bool), f"{label}: class attribute online must be a bool, got {online!r}")

    def select_contract() -> None:
        online_flag()
        _check_select_calls(label, bool(online), runs()[0][2])

    def trial_runs() -> pd.DataFrame:
        online_flag()
        curve = runs()[0][0]
        if isinstance(curve, Exception):
            _check_select_calls(label, bool(online), runs()[0][2])
            raise _fail(f"{label}: a {budget}-query trial on {where} raised {type(curve).__name__}: {curve}")
        return curve

    def curve_rule() -> pd.DataFrame:
        curve = trial_runs()
        n_prefs = curve["n_prefs"].to_numpy()
        _require(len(curve) > 0, f"{label}: the trial produced an empty curve")
        _require((np.diff(n_prefs) >= 0).all(), f"{label}: n_prefs is not non-decreasing: {n_prefs}")
        _require(n_prefs[-1] == budget, f"{label}: the curve ends at n_prefs={n_prefs[-1]}, "
                 f"not at the budget {budget}")
        _require(np.isfinite(curve["score"].to_numpy(dtype=float)).all(),
                 f"{label}: the curve has non-finite scores")
        _require((curve["online"] == online).all(), f"{label}: the curve's online column is not {online}")
        return curve

    def budget_rule() -> None:
        trial_runs()
        logged = runs()[0][1]
        _require(len(logged) == budget, f"{label}: the oracle logged {len(logged)} queries, not {budget}")

    def reproducible() -> None:
        (first, q1, _), (second, q2, _) = runs()
        trial_runs()
        _require(not isinstance(second, Exception), f"{label}: the second trial with seed {seed} raised {second}")
        differ = [i + 1 for i, (a, b) in enumerate(zip(q1, q2)) if a != b]
        _require(not differ and len(q1) == len(q2),
                 f"{label}: two trials with seed {seed} asked different queries "
                 f"(first at query {differ[0] if differ else min(len(q1), len(q2)) + 1}); "
                 "use context.rng for randomness")
        cols = ["n_prefs", "score", "value", "stderr"]
        assert isinstance(first, pd.DataFrame) and isinstance(second, pd.DataFrame)
        _require(first[cols].equals(second[cols]),
                 f"{label}: two trials with seed {seed} gave different curves: "
                 f"scores {first['score'].tolist()} vs {second['score'].tolist()}")

    yield Check(name, "online-flag", online_flag)
    yield Check(name, "select-contract", select_contract)
    yield Check(name, "trial-runs", trial_runs)
    yield Check(name, "curve", curve_rule)
    yield Check(name, "budget", budget_rule)
    yield Check(name, "reproducible", reproducible)


def check_strategy(factory: Callable, env_name: str | None = None, budget: int = 8, seed: int = 0,
                   batch_size: int = 3) -> pd.DataFrame:
    """Run every :func:`strategy_checks` rule; returns the first trial's curve."""
    return _run_all(strategy_checks(factory, env_name, budget, seed, batch_size))["curve"]


# --------------------------------------------------------------------------- labellers


def _dummy_pairs(n: int) -> PreferencePairs:
    """``n`` pairs of one-step trajectories (state 0 -> 0); labellers judge by ``returns``."""
    batch = Trajectories(np.zeros((n, 2), np.int64), np.zeros((n, 1), np.int64),
                         np.ones(n, np.int64), "offline")
    return PreferencePairs(batch, batch)


CHECK_REFERENCES = (0.0, 10.0)
"""``(random, optimal)`` return scale of the labeller checks' queries."""


def _queries(returns: np.ndarray) -> Queries:
    """Queries of one-step pairs paying ``returns`` (N, 2) on the scale ``CHECK_REFERENCES``."""
    return Queries(_dummy_pairs(len(returns)), np.asarray(returns, float)[..., None], *CHECK_REFERENCES)


def labeller_checks(factory: Callable[..., Labeller]) -> Iterator[Check]:
    """The rules of a labeller factory (called with no arguments), asked through
    :meth:`~pbrl_bench.Labeller.answer` with one-step queries on the return scale
    ``CHECK_REFERENCES`` (random 0, optimal 10).

    ``outcomes``: ``answer(queries, rng)`` gives ``(N,)`` values in {0, 0.5, 1, NaN (skip)}.
    ``deterministic``: the same labels for the same ``rng`` seed. ``prefers-higher``:
    the higher of two returns far apart (+100 vs −100) wins in at least 90% of 200 queries.
    """
    label = f"labeller {getattr(factory, '__qualname__', factory)!r}"
    name = getattr(factory, "__qualname__", str(factory))
    n = 200
    queries = _queries(np.random.default_rng(0).normal(scale=3.0, size=(n, 2)))
    outcomes = _once(lambda: [np.asarray(factory().answer(queries, np.random.default_rng(7)), dtype=float)
                              for _ in range(2)])

    def shape() -> None:
        first = outcomes()[0]
        _require(first.shape == (n,), f"{label}: label() of {n} pairs has shape {first.shape}, expected ({n},)")
        _require((np.isin(first, (0.0, 0.5, 1.0)) | np.isnan(first)).all(),
                 f"{label}: label() returned values outside {{0, 0.5, 1, nan}}")

    def deterministic() -> None:
        first, second = outcomes()
        _require(np.array_equal(first, second, equal_nan=True),
                 f"{label}: label() is not deterministic for the same rng seed")

    def prefers_higher() -> None:
        first_better = np.random.default_rng(1).random(n) < 0.5
        far = np.where(first_better[:, None], [100.0, -100.0], [-100.0, 100.0])
        labels = np.asarray(factory().answer(_queries(far), np.random.default_rng(2)))
        agreement = float((labels == first_better).mean())
        _require(agreement >= 0.9, f"{label}: preferred the higher return (+100 vs -100) in only "
                 f"{agreement:.0%} of {n} queries; expected >= 90%")

    yield Check(name, "outcomes", shape)
    yield Check(name, "deterministic", deterministic)
    yield Check(name, "prefers-higher", prefers_higher)


def check_labeller(factory: Callable[..., Labeller]) -> None:
    """Run every :func:`labeller_checks` rule."""
    _run_all(labeller_checks(factory))


# --------------------------------------------------------------------------- learners


def _true_model(env: Environment, mdp: TabularMDP) -> TableModel:
    """The true MDP as an enumerable learned model (u_T = 0)."""
    spec = model_spec(env)
    return TableModel(np.asarray(mdp.P), np.asarray(mdp.init), mdp.terminal_mask,
                      np.zeros((mdp.n_states, mdp.n_actions)), env.horizon, spec.featurize, spec.feature_of)


def learner_checks(
    factory: Callable[..., PolicyLearner],
    env_name: str | None = None,
    params: dict[str, Any] | None = None,
    tolerance: float = 0.0,
) -> Iterator[Check]:
    """The rules of a policy-learner factory, built as ``factory(**params)``, on an enumerable
    environment (the toy chain, or the installed ``env_name``).

    ``supported-models``: ``supported_models`` is a non-empty tuple of capabilities that
    includes ``EnumerableModel`` (the checks plan in enumerable models). ``policy``:
    ``optimize`` returns a :class:`~pbrl_bench.Policy` in a count model of a small dataset
    and accepts that policy back as ``warm_start``; its actions lie in the action space.
    ``optimal``: given the *true* MDP as the model and the true reward as the objective,
    the policy scores at least ``100 - tolerance`` (``random`` = 0, ``pi-star`` = 100) in
    the true environment: exact learners keep ``tolerance=0`` and must attain backward
    induction's value (to 1e-9); approximate ones pass the slack they can promise. A
    :class:`~pbrl_bench.TabularPolicy` is valued exactly, any other policy by Monte Carlo
    (2000 episodes, three standard errors of slack). The ``optimal`` check returns the score.
    """
    from pbrl_bench.api.model import EnumerableModel

    label = f"learner {getattr(factory, '__qualname__', factory)!r}"
    name = getattr(factory, "__qualname__", str(factory))

    def environment() -> tuple[Environment, TabularMDP]:
        env = registry.environment(env_name) if env_name else toy.ChainEnvironment()
        if not env_name:
            env.name = toy.NAMES["environment"]
        mdp = env.tabular_mdp()
        _require(mdp is not None, f"the learner checks need an enumerable environment; {env.name!r} is not")
        assert mdp is not None
        return env, mdp

    def supported() -> None:
        models = getattr(factory, "supported_models", ())
        _require(isinstance(models, tuple) and models, f"{label}: supported_models must be a non-empty tuple")
        _require(any(m in EnumerableModel.__mro__ for m in models),
                 f"{label}: supported_models {models} excludes EnumerableModel, which these checks need")

    def policy_rule() -> None:
        supported()
        env, mdp = environment()
        learner = factory(**(params or {}))
        offline = episodes_to_trajectories(env.generate_episodes(_concrete_variant(env), seed=0), env.horizon)
        model = toy.CountsFamily().fit(offline, model_spec(env), seed=0)
        objective = model.objective(base=TrueReward(step=lambda o, a, n, t: env.reward(o, a, n), table=mdp.R),
                                    transition_coef=-0.5)
        policy = learner.optimize(model, objective, seed=0)
        _require(isinstance(policy, Policy), f"{label}: optimize() returned {type(policy).__name__}, "
                 "not a pbrl_bench.Policy")
        policy = learner.optimize(model, objective, warm_start=policy, seed=1)
        _require(isinstance(policy, Policy), f"{label}: optimize(warm_start=...) returned "
                 f"{type(policy).__name__}, not a pbrl_bench.Policy")
        start = np.flatnonzero(mdp.init)[:1]
        action = np.asarray(policy.act(start, 0, np.random.default_rng(0)))
        _require(action.shape[:1] == (1,) and env.action_space.contains(action[0]),
                 f"{label}: the policy's act() gave {action!r}, not one action of {env.action_space}")

    def optimal() -> float:
        supported()
        env, mdp = environment()
        policy = factory(**(params or {})).optimize(_true_model(env, mdp), Objective(table=mdp.expected_reward()),
                                                    seed=0)
        _require(isinstance(policy, Policy), f"{label}: optimize() returned {type(policy).__name__}, "
                 "not a pbrl_bench.Policy")
        refs = reference_values(env)
        if isinstance(policy, TabularPolicy):
            value, slack = policy_value(mdp, policy.probs), 1e-9 * max(1.0, abs(refs.optimal))
        else:
            result = evaluate(env, policy, np.random.default_rng(0), episodes=2000)
            value, slack = result.value, 3 * result.stderr
        score = refs.score(value)
        needed = 100.0 - tolerance - 100.0 * slack / (refs.optimal - refs.random)
        _require(score >= needed,
                 f"{label}: in the true {env.name} MDP with the true reward the policy is worth "
                 f"{value:.6g} (score {score:.1f}), the optimum is {refs.optimal:.6g} "
                 f"(score 100; tolerance {tolerance:g})")
        return score

    yield Check(name, "supported-models", supported)
    yield Check(name, "policy", policy_rule)
    yield Check(name, "optimal", optimal)


def check_learner(factory: Callable[..., PolicyLearner], env_name: str | None = None,
                  params: dict[str, Any] | None = None, tolerance: float = 0.0) -> float:
    """Run every :func:`learner_checks` rule; returns the score of the ``optimal`` rule."""
    return _run_all(learner_checks(factory, env_name, params, tolerance))["optimal"]


# --------------------------------------------------------------------------- suites


def suite_checks(path: str | Path) -> Iterator[Check]:
    """The rules of a suite file. ``expands``: it loads
    (:func:`~pbrl_bench.experiment.suite.load_suite`), expands
    (:func:`~pbrl_bench.experiment.suite.expand`) to at least one trial, and every
    trial's dataset variant and plugin names resolve. ``parameters``: every trial's
    strategy, labeller and learner accept the trial's parameters. ``expands`` returns the trials.
    """
    from pbrl_bench.experiment.defaults import resolve
    from pbrl_bench.experiment.suite import expand, load_suite

    def expanded() -> list[TrialConfig]:
        try:
            trials = expand(load_suite(Path(path)))
            for trial in trials:
                check_variant(registry.environment(trial.env), trial.dataset)
        except PbrlBenchError as exc:
            raise _fail(f"suite {path}: {exc}") from exc
        _require(trials, f"suite {path}: expands to no trials")
        return trials

    trials = _once(expanded)

    def parameters() -> None:
        for trial in trials():
            settings = resolve(trial, registry.environment(trial.env))
            plugins = [("labeller", settings.labeller, trial.labeller_params),
                       ("learner", settings.learner, trial.learner_params)]
            if trial.kind == "elicitation":
                plugins.append(("strategy", trial.strategy, trial.strategy_params))
            for kind, name, params in plugins:
                try:
                    registry.get(kind, name).factory(**params)
                except Exception as exc:
                    raise _fail(f"suite {path}: {kind} {name!r} rejects {kind}_params {params!r}: "
                                f"{type(exc).__name__}: {exc}") from exc

    yield Check(Path(path).stem, "expands", trials)
    yield Check(Path(path).stem, "parameters", parameters)


def check_suite(path: str | Path) -> list[TrialConfig]:
    """Run every :func:`suite_checks` rule; returns the expanded trials."""
    return _run_all(suite_checks(path))["expands"]


# --------------------------------------------------------------------------- model families


def model_checks(factory: Callable[..., Any], env: Environment | None = None) -> Iterator[Check]:
    """The rules of a model-family factory (a :class:`~pbrl_bench.ModelFamily` subclass), on the
    toy chain's data or on ``env``'s (an instance with a concrete dataset variant).

    ``spaces``: ``observation_spaces`` and ``action_spaces`` are non-empty tuples of gymnasium
    space classes that include the environment's. ``fit``: ``fit(data, spec, seed)`` returns a
    :class:`~pbrl_bench.LearnedModel` of the environment's horizon, and two fits with one seed
    agree on ``u_T``. ``u-t``: ``u_T`` of a batch of the data's (obs, action) has one finite,
    non-negative value per row. ``simulate``: rollouts of uniformly random actions are
    ``"simulated"`` trajectories of the horizon (of one decision with ``horizon=1``, a query
    length), starting at start observations of the data.
    ``refit``: ``fit(..., previous=model)`` on the data returns a learned model.
    """
    from pbrl_bench.api.model import LearnedModel
    from pbrl_bench.api.policy import UniformRandomPolicy

    label = f"model family {getattr(factory, '__qualname__', factory)!r}"
    name = getattr(factory, "__qualname__", str(factory))
    target = env if env is not None else toy.ChainEnvironment()

    def data() -> Trajectories:
        episodes = target.generate_episodes(_concrete_variant(target), seed=0)
        return episodes_to_trajectories(episodes, target.horizon, target.observation_key)

    offline = _once(data)
    fitted = _once(lambda: [factory().fit(offline(), model_spec(target), seed=3) for _ in range(2)])

    def spaces() -> None:
        for attr, space in (("observation_spaces", target.observation_space),
                            ("action_spaces", target.action_space)):
            kinds = getattr(factory(), attr, None)
            _require(isinstance(kinds, tuple) and kinds and all(isinstance(k, type) for k in kinds),
                     f"{label}: {attr} must be a non-empty tuple of gymnasium space classes, got {kinds!r}")
            assert isinstance(kinds, tuple)
            _require(isinstance(space, kinds), f"{label}: {attr} {kinds} excludes the check's {space}")

    def batch() -> tuple[np.ndarray, np.ndarray]:
        trajectories = offline()
        mask = trajectories.mask
        return trajectories.observations[:, :-1][mask][:16], trajectories.actions[mask][:16]

    def fit() -> None:
        spaces()
        first, second = fitted()
        _require(isinstance(first, LearnedModel), f"{label}: fit() returned {type(first).__name__}, "
                 "not a pbrl_bench.LearnedModel")
        _require(first.horizon == target.horizon, f"{label}: the model's horizon {first.horizon} is not "
                 f"the environment's {target.horizon}")
        obs, actions = batch()
        _require(np.array_equal(first.u_T(obs, actions), second.u_T(obs, actions)),
                 f"{label}: two fits with the same seed disagree on u_T")

    def u_t() -> None:
        fit()
        obs, actions = batch()
        u = np.asarray(fitted()[0].u_T(obs, actions))
        _require(u.shape == (len(obs),), f"{label}: u_T of {len(obs)} steps has shape {u.shape}")
        _require(np.isfinite(u).all() and (u >= 0).all(), f"{label}: u_T must be finite and >= 0")

    def simulate() -> None:
        fit()
        rollouts = fitted()[0].simulate(UniformRandomPolicy(target.action_space), 8, np.random.default_rng(0))
        _require(isinstance(rollouts, Trajectories) and len(rollouts) == 8 and rollouts.source == "simulated",
                 f"{label}: simulate(policy, 8, rng) must return 8 'simulated' Trajectories")
        _require(rollouts.horizon == target.horizon, f"{label}: simulated horizon {rollouts.horizon} is not "
                 f"{target.horizon}")
        short = fitted()[0].simulate(UniformRandomPolicy(target.action_space), 2, np.random.default_rng(0),
                                     horizon=1)
        _require(short.horizon == 1, f"{label}: simulate(policy, 2, rng, horizon=1) has horizon {short.horizon}")
        starts = {np.asarray(o).tobytes() for o in offline().observations[:, 0]}
        _require(all(np.asarray(o).tobytes() in starts for o in rollouts.observations[:, 0]),
                 f"{label}: a simulated rollout starts outside the data's start observations")

    def refit() -> None:
        fit()
        again = factory().fit(offline(), model_spec(target), seed=3, previous=fitted()[0])
        _require(isinstance(again, LearnedModel), f"{label}: a refit returned {type(again).__name__}")

    yield Check(name, "spaces", spaces)
    yield Check(name, "fit", fit)
    yield Check(name, "u-t", u_t)
    yield Check(name, "simulate", simulate)
    yield Check(name, "refit", refit)


def check_model(factory: Callable[..., Any], env: Environment | None = None) -> None:
    """Run every :func:`model_checks` rule."""
    _run_all(model_checks(factory, env))
