"""Contract checks of an :class:`~pbrl_bench.Environment` instance."""

from __future__ import annotations

import copy
import math
import pickle
from collections.abc import Iterator
from numbers import Real
from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench.api.environment import Environment, EnvironmentDefaults
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.references import ReferenceValues
from pbrl_bench.api.tabular import TabularMDP
from pbrl_bench.sealed.seal import check_parts, seal_of
from pbrl_bench.testing.base import Check, concrete_variant, fail, once, require, run_all

FEATURE_OF = ("state-action", "next-state")


def environment_checks(env: Environment) -> Iterator[Check]:
    """The rules of an :class:`~pbrl_bench.Environment` instance.

    ``attributes``: the class attributes (``defaults`` an ``EnvironmentDefaults`` or ``None``).
    ``make``: ``make_for_models()`` (``make()``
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
    ``make_for_models()`` does, and ends them where it does. ``featurizer``: ``featurizer()``
    is what a sealed trial sends its worker: it pickles, refers to no environment module (the
    one line a sealed run fails with otherwise) and, unpickled, gives ``features()``'s values.
    ``references``: the score's 0 and 100 are known: an environment without ``tabular_mdp()``
    gives ``optimal_policy()`` (a ``Policy``) or ``reference_returns()`` (``ReferenceValues``).
    """
    name = env.name or type(env).__name__
    label = f"environment {name!r}"
    episodes = once(lambda: _check_env_episodes(env, label))
    yield Check(name, "attributes", lambda: _check_env_attributes(env, label))
    yield Check(name, "make", lambda: _check_env_make(env, label))
    yield Check(name, "features", lambda: _check_env_features(env, label))
    yield Check(name, "episodes", episodes)
    yield Check(name, "picture", lambda: _check_env_picture(env, label, episodes()))
    yield Check(name, "featurizer", lambda: _check_featurizer(env, label))
    yield Check(name, "references", lambda: _check_references(env, label))
    if env.tabular_mdp() is not None:
        mdp = env.tabular_mdp()
        assert mdp is not None
        yield Check(name, "tabular-mdp", lambda: _check_tabular_mdp(env, mdp, label, episodes()))
    if env.vector_step() is not None:
        yield Check(name, "vector-step", lambda: _check_vector_step(env, label))


def check_environment(env: Environment) -> None:
    """Run every :func:`environment_checks` rule."""
    run_all(environment_checks(env))


def _check_env_attributes(env: Environment, label: str) -> None:
    for attr in ("horizon", "r_max", "feature_dim", "feature_of", "dataset_variants"):
        require(hasattr(env, attr), f"{label}: missing class attribute {attr!r}")
    for attr in ("horizon", "feature_dim"):
        value = getattr(env, attr)
        require(
            isinstance(value, int) and not isinstance(value, bool) and value > 0,
            f"{label}: {attr} must be a positive int, got {value!r}",
        )
    require(
        isinstance(env.r_max, Real) and math.isfinite(env.r_max) and env.r_max > 0,
        f"{label}: r_max must be a finite number > 0, got {env.r_max!r}",
    )
    memory = env.trial_memory_mb
    require(
        memory is None or isinstance(memory, int) and not isinstance(memory, bool) and memory > 0,
        f"{label}: trial_memory_mb must be a positive int (MiB) or None, got {memory!r}",
    )
    require(
        env.feature_of in FEATURE_OF,
        f"{label}: feature_of must be one of {FEATURE_OF}, got {env.feature_of!r}",
    )
    variants = env.dataset_variants
    require(
        isinstance(variants, (tuple, list))
        and len(variants) > 0
        and all(isinstance(v, str) for v in variants),
        f"{label}: dataset_variants must be a non-empty tuple of str, got {variants!r}",
    )
    require(
        isinstance(env.observation_space, gym.Space) and isinstance(env.action_space, gym.Space),
        f"{label}: observation_space and action_space must be gymnasium spaces",
    )
    require(env.defaults is None or isinstance(env.defaults, EnvironmentDefaults),
            f"{label}: defaults must be a pbrl_bench.EnvironmentDefaults or None, "
            f"got {type(env.defaults).__name__}")


def _check_references(env: Environment, label: str) -> None:
    if env.tabular_mdp() is not None:
        return
    policy, declared = env.optimal_policy(), env.reference_returns()
    require(policy is not None or declared is not None,
            f"{label}: without tabular_mdp() it must give optimal_policy() or reference_returns() "
            "(the score's 100 is otherwise unknown)")
    require(policy is None or isinstance(policy, Policy),
            f"{label}: optimal_policy() returned {type(policy).__name__}, not a pbrl_bench.Policy")
    require(declared is None or isinstance(declared, ReferenceValues),
            f"{label}: reference_returns() returned {type(declared).__name__}, not a pbrl_bench.ReferenceValues")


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
    require(isinstance(raw, gym.Env), f"{label}: make() returned {type(raw).__name__}, not a gymnasium.Env")
    if env.observation_key is not None:
        require(isinstance(raw.observation_space, gym.spaces.Dict)
                 and env.observation_key in raw.observation_space.spaces,
                 f"{label}: observation_key {env.observation_key!r} is not a key of make()'s Dict "
                 f"observation space {raw.observation_space}")
    raw.close()
    first, second = env.make_for_models(), env.make_for_models()
    try:
        require(first.observation_space == env.observation_space,
                 f"{label}: make_for_models().observation_space {first.observation_space} differs from "
                 f"env.observation_space {env.observation_space}")
        require(first.action_space == env.action_space,
                 f"{label}: make().action_space {first.action_space} differs from "
                 f"env.action_space {env.action_space}")
        for seed in (0, 1):
            a = _replay(first, env.action_space, env.horizon, seed)
            b = _replay(second, env.action_space, env.horizon, seed)
            require(
                len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True)),
                f"{label}: make() is not deterministic: two episodes with reset(seed={seed}) "
                "and the same actions differ",
            )
            require(env.observation_space.contains(a[0]),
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
                require(np.array_equal(next_obs[0], true_next),
                         f"{label}: vector_step() moved {obs!r} under action {action!r} to {next_obs[0]!r}; "
                         f"make_for_models() to {true_next!r} (reset seed {seed}, step {t})")
                require(bool(ended[0]) == (terminated or truncated),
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
    require(features.shape == (n, h, env.feature_dim),
             f"{label}: features() of ({n}, {h}) inputs has shape {features.shape}, "
             f"expected {(n, h, env.feature_dim)}")
    require(np.issubdtype(features.dtype, np.floating),
             f"{label}: features() must be a float array, got dtype {features.dtype}")
    require(np.isfinite(features).all(), f"{label}: features() returned non-finite values")
    if env.time_dependent_reward:
        rewards = np.asarray(env.reward(obs, actions, next_obs, t=np.broadcast_to(np.arange(h), (n, h))))
    else:
        rewards = np.asarray(env.reward(obs, actions, next_obs))
    require(rewards.shape == (n, h),
             f"{label}: reward() of ({n}, {h}) inputs has shape {rewards.shape}, expected {(n, h)}")
    require(np.isfinite(rewards).all(), f"{label}: reward() returned non-finite values")


def _check_featurizer(env: Environment, label: str) -> None:
    try:
        featurize = env.featurizer()
        check_parts({"featurizer": featurize}, seal_of(env, None))
    except PbrlBenchError as exc:
        raise fail(f"{label}: {exc}") from None
    n, h = 3, min(env.horizon, 7)
    inputs = [_samples(space, (n, h), seed) for space, seed in
              ((env.observation_space, 0), (env.action_space, 1), (env.observation_space, 2))]
    got = np.asarray(pickle.loads(pickle.dumps(featurize))(*inputs))
    require(got.shape == (n, h, env.feature_dim) and np.allclose(got, env.features(*inputs), rtol=1e-5, atol=1e-6),
            f"{label}: the unpickled featurizer() differs from features() on ({n}, {h}) inputs")


def _check_env_episodes(env: Environment, label: str) -> list[Any]:
    variant = concrete_variant(env)
    runs = [env.generate_episodes(variant, seed=0) for _ in range(2)]
    require(len(runs[0]) > 0, f"{label}: generate_episodes({variant!r}, 0) returned no episodes")
    require(len(runs[0]) == len(runs[1]),
             f"{label}: generate_episodes({variant!r}, 0) is not deterministic (episode counts)")
    key = env.observation_key
    for i, (a, b) in enumerate(zip(*runs, strict=True)):
        obs, actions = np.asarray(a.observations if key is None else a.observations[key]), np.asarray(a.actions)
        other = np.asarray(b.observations if key is None else b.observations[key])
        require(np.array_equal(obs, other) and np.array_equal(actions, np.asarray(b.actions)),
                 f"{label}: generate_episodes({variant!r}, 0) is not deterministic "
                 f"(episode {i} differs between two calls)")
        require(1 <= len(actions) <= env.horizon and len(obs) == len(actions) + 1,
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
        require(isinstance(html, str) and html.strip(),
                 f"{label}: render_trajectory of {n} decisions returned {type(html).__name__} "
                 f"{html!r:.40}; expected non-empty HTML text")
        require("<script" not in html.lower(), f"{label}: render_trajectory must not return a script")


def _check_tabular_mdp(env: Environment, mdp: TabularMDP, label: str, episodes: list[Any]) -> None:
    P = np.asarray(mdp.P)
    require(P.ndim == 3 and P.shape[0] == P.shape[2],
             f"{label}: tabular_mdp().P must have shape (S, A, S), got {P.shape}")
    S, A = P.shape[:2]
    require((P >= 0).all() and np.allclose(P.sum(axis=-1), 1.0, atol=1e-8),
             f"{label}: tabular_mdp().P rows must be distributions (>= 0, summing to 1)")
    R = np.asarray(mdp.R)
    require(R.shape in ((S, A), (S, A, S)),
             f"{label}: tabular_mdp().R must have shape {(S, A)} or {(S, A, S)}, got {R.shape}")
    require(np.isfinite(R).all() and np.abs(R).max() <= env.r_max * (1 + 1e-9),
             f"{label}: tabular_mdp().R must be finite with |R| <= r_max={env.r_max}")
    init = np.asarray(mdp.init)
    require(init.shape == (S,) and (init >= 0).all() and np.isclose(init.sum(), 1.0),
             f"{label}: tabular_mdp().init must be a distribution of shape {(S,)}")
    require(mdp.horizon == env.horizon,
             f"{label}: tabular_mdp().horizon={mdp.horizon} differs from horizon={env.horizon}")
    require(mdp.terminal is None or np.asarray(mdp.terminal).shape == (S,),
             f"{label}: tabular_mdp().terminal must be None or of shape {(S,)}")
    for space, n, what in ((env.observation_space, S, "states"), (env.action_space, A, "actions")):
        require(not isinstance(space, gym.spaces.Discrete) or space.n == n,
                 f"{label}: tabular_mdp() has {n} {what} but the space has {space}")
    # The exact MDP must pay what env.reward() pays along the generated episodes.
    for i, episode in enumerate(episodes[:20]):
        obs, actions = np.asarray(episode.observations), np.asarray(episode.actions)
        table = mdp.R[obs[:-1], actions] if mdp.R.ndim == 2 else mdp.R[obs[:-1], actions, obs[1:]]
        paid = np.asarray(env.reward(obs[:-1], actions, obs[1:]))
        require(np.allclose(table, paid),
                 f"{label}: reward() along episode {i} differs from tabular_mdp().R")


