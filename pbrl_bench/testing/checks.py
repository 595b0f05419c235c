"""Contract checks a plugin author can run on a plugin (as scikit-learn's ``check_estimator``).

Each ``check_*`` function exercises one plugin kind against the contract of
``DESIGN.md`` and raises :class:`AssertionError` with a one-line message naming
the broken rule; it returns normally (or returns what it built) when the plugin
conforms. Use them in a plugin's own test suite::

    from pbrl_bench.testing import check_strategy

    def test_my_strategy():
        check_strategy(MyStrategy)

The checks are fast (a few seconds each on a laptop CPU) and need no Ray.
``check_strategy`` and ``check_learner`` use an installed tabular environment
(``star-mdp`` by default); ``check_strategy`` builds its offline dataset into
the dataset cache (``PBRL_BENCH_DATA``) when it is missing.
"""

from __future__ import annotations

import contextlib
import copy
import math
import tempfile
from collections.abc import Callable, Iterator
from numbers import Real
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.labeller import Labeller
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.policy import Policy, TabularPolicy
from pbrl_bench.api.strategy import ElicitationContext, OnlineContext
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import check_variant, episodes_to_trajectories
from pbrl_bench.experiment.evaluation import evaluate, reference_values
from pbrl_bench.experiment.loop import run_trial
from pbrl_bench.mdp.tabular import TabularMDP, policy_value
from pbrl_bench.run import registry
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
from pbrl_bench_plugins.models.tabular_model import TabularModel

__all__ = ["check_environment", "check_labeller", "check_learner", "check_strategy", "check_suite"]

FEATURE_OF = ("state-action", "next-state")


def _fail(message: str) -> AssertionError:
    return AssertionError(message)


def _require(condition: Any, message: str) -> None:
    if not condition:
        raise _fail(message)


# --------------------------------------------------------------------------- environments


def check_environment(env: Environment) -> None:
    """Check an :class:`~pbrl_bench.Environment` instance.

    Checks the class attributes; that ``make_for_models()`` (``make()``
    reduced to ``observation_key``) is a ``gymnasium.Env`` with the plugin's
    spaces that replays exactly for a reset seed and a fixed action sequence;
    the shapes of ``features`` ``(N, H, F)`` and ``reward`` ``(N, H)`` on
    batched inputs; that ``generate_episodes`` is deterministic
    for a seed and its episodes have ``len(observations) == len(actions) + 1
    <= horizon + 1``; and, when ``tabular_mdp()`` is not ``None``, that the
    exact MDP is a proper distribution consistent with the spaces, the horizon,
    ``r_max`` and the rewards the true environment pays.
    """
    label = f"environment {getattr(env, 'name', type(env).__name__)!r}"
    _check_env_attributes(env, label)
    _check_env_make(env, label)
    _check_env_features(env, label)
    episodes = _check_env_episodes(env, label)
    mdp = env.tabular_mdp()
    if mdp is not None:
        _check_tabular_mdp(env, mdp, label, episodes)


def _check_env_attributes(env: Environment, label: str) -> None:
    for attr in ("name", "horizon", "r_max", "feature_dim", "feature_of", "dataset_variants"):
        _require(hasattr(env, attr), f"{label}: missing class attribute {attr!r}")
    _require(isinstance(env.name, str) and env.name, f"{label}: name must be a non-empty str")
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
    trace = [np.asarray(obs)]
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


@contextlib.contextmanager
def _registered(kind: str, factory: Callable) -> Iterator[str]:
    """Register ``factory`` under a temporary name for the duration of the check.

    :func:`pbrl_bench.run_trial` resolves plugins by name, so the (wrapped)
    factory is added to the process-wide registry and removed afterwards.
    """
    plugins = registry.registry()[kind]
    name = f"pbrl-bench-check/{getattr(factory, '__qualname__', type(factory).__name__)}"
    plugins[name] = registry.PluginInfo(kind, name, factory, "pbrl_bench.testing", "0")
    try:
        yield name
    finally:
        plugins.pop(name, None)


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


def check_strategy(
    factory: Callable,
    env_name: str = "star-mdp",
    budget: int = 8,
    seed: int = 0,
    batch_size: int = 3,
) -> pd.DataFrame:
    """Check an elicitation-strategy factory (usually an ``ElicitationStrategy`` subclass).

    ``factory.online`` must be a bool. Two trials of ``budget`` queries on
    ``env_name`` with the same ``seed`` run through :func:`pbrl_bench.run_trial`
    (batches of ``batch_size``, so the last batch is smaller whenever
    ``budget % batch_size``); every ``select(context, n_pairs)`` must return
    ``PreferencePairs`` of exactly ``n_pairs``, the context must be an
    ``OnlineContext`` iff the strategy is online, the curve must have
    non-decreasing ``n_prefs`` ending at ``budget`` and finite scores, and the
    two trials must ask the same queries and give identical curves (so a
    strategy must draw its randomness from ``context.rng`` only). Returns the curve.
    """
    label = f"strategy {getattr(factory, '__qualname__', factory)!r}"
    online = getattr(factory, "online", None)
    _require(isinstance(online, bool), f"{label}: class attribute online must be a bool, "
             f"got {online!r}")
    curves, queries = [], []
    for _ in range(2):
        calls: list[tuple[Any, int, Any]] = []
        with _registered("strategy", _recording(factory, calls)) as name, \
                tempfile.TemporaryDirectory(prefix="pbrl-bench-check-") as trial_dir:
            config = TrialConfig(env=env_name, strategy=name, budget=budget, seed=seed,
                                 batch_size=batch_size)
            try:
                curve = run_trial(config, trial_dir=trial_dir)
            except Exception as exc:
                _check_select_calls(label, online, calls)
                raise _fail(f"{label}: a {budget}-query trial on {env_name} raised "
                            f"{type(exc).__name__}: {exc}") from exc
            queries.append((Path(trial_dir) / "queries.jsonl").read_text().splitlines())
        _check_select_calls(label, online, calls)
        curves.append(curve)
    curve = curves[0]
    n_prefs = curve["n_prefs"].to_numpy()
    _require(len(curve) > 0, f"{label}: the trial produced an empty curve")
    _require((np.diff(n_prefs) >= 0).all(), f"{label}: n_prefs is not non-decreasing: {n_prefs}")
    _require(n_prefs[-1] == budget, f"{label}: the curve ends at n_prefs={n_prefs[-1]}, "
             f"not at the budget {budget}")
    _require(np.isfinite(curve["score"].to_numpy(dtype=float)).all(),
             f"{label}: the curve has non-finite scores")
    _require((curve["online"] == online).all(),
             f"{label}: the curve's online column is not {online}")
    _require(len(queries[0]) == budget, f"{label}: the oracle logged {len(queries[0])} "
             f"queries, not {budget}")
    differ = [i + 1 for i, (a, b) in enumerate(zip(*queries, strict=True)) if a != b]
    _require(not differ, f"{label}: two trials with seed {seed} asked different queries "
             f"(first at query {differ[0] if differ else 0}); use context.rng for randomness")
    cols = ["n_prefs", "score", "value", "stderr"]
    _require(curves[0][cols].equals(curves[1][cols]),
             f"{label}: two trials with seed {seed} gave different curves: "
             f"scores {curves[0]['score'].tolist()} vs {curves[1]['score'].tolist()}")
    return curve


# --------------------------------------------------------------------------- labellers


def _dummy_pairs(n: int) -> PreferencePairs:
    """``n`` pairs of one-step trajectories (state 0 -> 0); labellers judge by ``returns``."""
    batch = Trajectories(np.zeros((n, 2), np.int64), np.zeros((n, 1), np.int64),
                         np.ones(n, np.int64), "offline")
    return PreferencePairs(batch, batch)


def check_labeller(factory: Callable[..., Labeller]) -> None:
    """Check a labeller factory (called with no arguments).

    ``label(pairs, returns, rng)`` must give ``(N,)`` values in {0, 1}, the
    same labels for the same ``rng`` seed, and prefer the higher of two
    returns far apart (+100 vs −100) in at least 90% of 200 queries.
    """
    label = f"labeller {getattr(factory, '__qualname__', factory)!r}"
    labeller = factory()
    n = 200
    pairs = _dummy_pairs(n)
    returns = np.random.default_rng(0).normal(scale=3.0, size=(n, 2))
    outcomes = [
        np.asarray(labeller.label(pairs, returns, np.random.default_rng(7))) for _ in range(2)
    ]
    _require(outcomes[0].shape == (n,), f"{label}: label() of {n} pairs has shape "
             f"{outcomes[0].shape}, expected ({n},)")
    _require(np.isin(outcomes[0], (0, 1)).all(),
             f"{label}: label() returned values outside {{0, 1}}")
    _require(np.array_equal(outcomes[0], outcomes[1]),
             f"{label}: label() is not deterministic for the same rng seed")
    first_better = np.random.default_rng(1).random(n) < 0.5
    far = np.where(first_better[:, None], [100.0, -100.0], [-100.0, 100.0])
    labels = np.asarray(labeller.label(pairs, far, np.random.default_rng(2)))
    agreement = float((labels == first_better).mean())
    _require(agreement >= 0.9, f"{label}: preferred the higher return (+100 vs -100) in only "
             f"{agreement:.0%} of {n} queries; expected >= 90%")


# --------------------------------------------------------------------------- learners


def _true_model(env: Environment, mdp: TabularMDP) -> TabularModel:
    """A :class:`TabularModel` whose every ensemble member is the true MDP (u_T = 0)."""
    S, A = mdp.n_states, mdp.n_actions
    ensemble = TabularTransitionEnsemble(S, A, kind="counts", n_members=2)
    ensemble.P_ = np.stack([mdp.P, mdp.P])
    ensemble.mean_ = np.asarray(mdp.P)
    ensemble.disagreement_ = np.zeros((S, A))
    ensemble.init_ = np.asarray(mdp.init)
    ensemble.terminal_ = mdp.terminal_mask
    return TabularModel(ensemble, env.horizon, env.r_max, env.features, env.feature_of)


def check_learner(
    factory: Callable[..., PolicyLearner],
    env_name: str = "star-mdp",
    params: dict[str, Any] | None = None,
    tolerance: float = 0.0,
) -> float:
    """Check a policy-learner factory, built as ``factory(**params)``, on a tabular environment.

    ``optimize`` must return a :class:`~pbrl_bench.Policy` in the learned
    tabular model of a small dataset of ``env_name`` (and accept that policy
    back as ``warm_start``), whose actions lie in the action space. Given the
    *true* MDP as the model and the true reward table as the objective, the
    policy must score at least ``100 - tolerance`` on the 0-100 scale
    (``random`` = 0, ``pi-star`` = 100) in the true environment: exact learners
    keep ``tolerance=0`` and must attain the optimal value of backward
    induction (to 1e-9); approximate learners (e.g. SB3 PPO) pass the slack
    they can promise with ``params`` such a check can afford. A
    :class:`~pbrl_bench.TabularPolicy` is valued exactly; any other policy by
    Monte Carlo (2000 episodes, three standard errors of slack). Returns that score.
    """
    label = f"learner {getattr(factory, '__qualname__', factory)!r}"
    env: Environment = registry.environment(env_name)
    mdp = env.tabular_mdp()
    _require(mdp is not None, f"check_learner needs a tabular environment; {env_name!r} is not")
    learner = factory(**(params or {}))
    episodes = env.generate_episodes(_concrete_variant(env), seed=0)
    offline = episodes_to_trajectories(episodes, env.horizon)
    ensemble = TabularTransitionEnsemble(mdp.n_states, mdp.n_actions, kind="counts", seed=0)
    ensemble.fit(offline)
    model = TabularModel(ensemble, env.horizon, env.r_max, env.features, env.feature_of)
    objective = model.objective(base=mdp.expected_reward(model.P), transition_coef=-0.5)
    rng = np.random.default_rng(0)
    policy = learner.optimize(model, objective, seed=0)
    _require(isinstance(policy, Policy), f"{label}: optimize() returned "
             f"{type(policy).__name__}, not a pbrl_bench.Policy")
    policy = learner.optimize(model, objective, warm_start=policy, seed=1)
    _require(isinstance(policy, Policy), f"{label}: optimize(warm_start=...) returned "
             f"{type(policy).__name__}, not a pbrl_bench.Policy")
    start = np.flatnonzero(mdp.init)[:1]
    action = np.asarray(policy.act(start, 0, rng))
    _require(action.shape[:1] == (1,) and env.action_space.contains(action[0]),
             f"{label}: the policy's act() gave {action!r}, not one action of {env.action_space}")

    truth = _true_model(env, mdp)
    policy = learner.optimize(truth, Objective(table=mdp.expected_reward()), seed=0)
    _require(isinstance(policy, Policy), f"{label}: optimize() returned "
             f"{type(policy).__name__}, not a pbrl_bench.Policy")
    refs = reference_values(env)
    if isinstance(policy, TabularPolicy):
        value, slack = policy_value(mdp, policy.probs), 1e-9 * max(1.0, abs(refs.optimal))
    else:
        result = evaluate(env, policy, np.random.default_rng(0), episodes=2000)
        value, slack = result.value, 3 * result.stderr
    score = refs.score(value)
    needed = 100.0 - tolerance - 100.0 * slack / (refs.optimal - refs.random)
    _require(score >= needed,
             f"{label}: in the true {env_name} MDP with the true reward the policy is worth "
             f"{value:.6g} (score {score:.1f}), the optimum is {refs.optimal:.6g} "
             f"(score 100; tolerance {tolerance:g})")
    return score


# --------------------------------------------------------------------------- suites


def check_suite(path: str | Path) -> list[TrialConfig]:
    """Check a suite file: it loads, expands, and every plugin name and parameter resolves.

    Loads with :func:`pbrl_bench.experiment.suite.load_suite`, expands with
    :func:`pbrl_bench.experiment.suite.expand`, checks every trial's dataset variant and
    constructs its strategy, labeller and learner with the trial's parameters.
    Returns the expanded trials.
    """
    from pbrl_bench.experiment.suite import expand, load_suite

    try:
        trials = expand(load_suite(Path(path)))
        for trial in trials:
            check_variant(registry.environment(trial.env), trial.dataset)
    except PbrlBenchError as exc:
        raise _fail(f"suite {path}: {exc}") from exc
    for trial in trials:
        plugins = [("labeller", trial.labeller, trial.labeller_params),
                   ("learner", trial.learner, trial.learner_params)]
        if trial.kind == "elicitation":
            plugins.append(("strategy", trial.strategy, trial.strategy_params))
        for kind, name, params in plugins:
            try:
                registry.get(kind, name).factory(**params)
            except Exception as exc:
                raise _fail(f"suite {path}: {kind} {name!r} rejects {kind}_params {params!r}: "
                            f"{type(exc).__name__}: {exc}") from exc
    _require(trials, f"suite {path}: expands to no trials")
    return trials
