"""One trial in-process: the elicitation loop of DESIGN.md (paper Algorithm 3)."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
import yaml

from pbrl_bench import registry
from pbrl_bench.config import TrialConfig
from pbrl_bench.datasets import data_dir, load_offline
from pbrl_bench.environment import Environment
from pbrl_bench.errors import PbrlBenchError
from pbrl_bench.evaluation import ReferenceValues, evaluate, optimal_policy, random_policy, reference_values
from pbrl_bench.models.factored import FactoredTransitionEnsemble
from pbrl_bench.models.factored_model import FactoredModel
from pbrl_bench.models.reward import RewardEnsemble
from pbrl_bench.models.tabular_model import TabularModel
from pbrl_bench.models.transition import TabularTransitionEnsemble
from pbrl_bench.oracle import Oracle
from pbrl_bench.strategy import ElicitationContext, ElicitationStrategy, OnlineContext
from pbrl_bench.trajectories import PreferencePairs, Trajectories

log = logging.getLogger(__name__)

CURVE_COLUMNS = [
    "env", "dataset", "strategy", "labeller", "learner", "seed", "online",
    "n_prefs", "score", "value", "stderr",
]
_FALLBACK = {"batch_size": 4, "lambda_T": 0.5, "lambda_R": 0.1, "transition_model": "mlp", "reward_model": "mlp"}
Reporter = Callable[[dict[str, Any]], None]
TransitionFit = Callable[[Trajectories, Any], Any]
TRANSITION_STEPS = 500
"""Full-batch Adam steps of a tabular transition fit from scratch."""
REFIT_STEPS = 200
"""Steps of a warm-started refit on grown data (PbOP; ALGORITHMS.md: a few hundred)."""
FACTORED_STEPS = 3000
"""Minibatch Adam steps of a factored transition fit from scratch (1024 transitions per member)."""
FACTORED_REFIT_STEPS = 500
"""Minibatch steps of a warm-started factored refit."""


@dataclass(frozen=True)
class Settings:
    """A trial's hyper-parameters after filling ``None`` from the environment's defaults."""

    batch_size: int
    lambda_T: float
    lambda_R: float
    transition_model: str
    reward_model: str


def resolve(config: TrialConfig, env: Environment) -> Settings:
    values = {}
    for key, fallback in _FALLBACK.items():
        value = getattr(config, key)
        values[key] = value if value is not None else env.defaults.get(key, fallback)
    return Settings(**values)


def _seeds(seed: int) -> dict[str, np.random.Generator | int]:
    """Independent streams per role, all derived from the trial seed."""
    roles = ("transitions", "rewards", "bootstrap", "strategy", "oracle", "evaluation")
    children = np.random.SeedSequence(seed).spawn(len(roles))
    return {role: np.random.default_rng(child) for role, child in zip(roles, children)}


def _fit_transitions(env: Environment, settings: Settings, seed: int) -> TransitionFit:
    """A fit function ``(data, previous) -> learned model``.

    Discrete observations get a ``TabularModel``, MultiDiscrete ones a
    ``FactoredModel``. The first fit (``previous`` None) is cached beside the
    datasets; PbOP's refits on growing data continue from the previous model
    for fewer steps (``REFIT_STEPS``).
    """
    obs_space, act_space = env.observation_space, env.action_space
    if not hasattr(act_space, "n") or not (hasattr(obs_space, "n") or hasattr(obs_space, "nvec")):
        raise PbrlBenchError(
            f"{env.name}: learned models need Discrete actions and Discrete or MultiDiscrete observations"
        )
    cache = data_dir() / "models"

    def fit_tabular(data: Trajectories, previous: TabularModel | None = None) -> TabularModel:
        steps = TRANSITION_STEPS if previous is None else REFIT_STEPS
        ensemble = TabularTransitionEnsemble(
            int(obs_space.n), int(act_space.n), kind=settings.transition_model, steps=steps, seed=seed
        )
        if previous is None:
            ensemble.fit(data, cache_dir=cache)
        else:
            ensemble.fit(data, warm_start=previous.ensemble)
        return TabularModel(ensemble, env.horizon, env.r_max, env.features, env.feature_of)

    def fit_factored(data: Trajectories, previous: FactoredModel | None = None) -> FactoredModel:
        steps = FACTORED_STEPS if previous is None else FACTORED_REFIT_STEPS
        ensemble = FactoredTransitionEnsemble(
            obs_space.nvec, int(act_space.n), joint=env.defaults.get("joint_factors", ()), steps=steps, seed=seed
        )
        if previous is None:
            ensemble.fit(data, cache_dir=cache)
        else:
            ensemble.fit(data, warm_start=previous.ensemble)
        return FactoredModel(ensemble, data, env.horizon, env.r_max, env.features, env.feature_of)

    return fit_tabular if hasattr(obs_space, "n") else fit_factored


def _true_reward(env: Environment, model: TabularModel | FactoredModel):
    """The true reward as a learned model's ``base``: an (S, A) table under ``T_hat``
    for tabular models, a step function ``(obs, actions, next_obs, t)`` otherwise."""
    mdp = env.tabular_mdp()
    if mdp is not None:
        return mdp.expected_reward(model.P)

    def base(obs, actions, next_obs, t):
        if env.time_dependent_reward:
            return env.reward(obs, actions, next_obs, t=t)
        return env.reward(obs, actions, next_obs)

    return base


def _row(config: TrialConfig, strategy: str, online: bool, n_prefs: int, value: float,
         stderr: float, refs: ReferenceValues) -> dict[str, Any]:
    return {
        "env": config.env, "dataset": config.dataset, "strategy": strategy,
        "labeller": config.labeller, "learner": config.learner, "seed": config.seed,
        "online": online, "n_prefs": n_prefs, "score": refs.score(value),
        "value": value, "stderr": stderr,
    }


def run_trial(
    config: TrialConfig | dict[str, Any],
    trial_dir: str | Path | None = None,
    report: Reporter | None = None,
) -> pd.DataFrame:
    """Run one trial and return its curve (one row per checkpoint, ``CURVE_COLUMNS``).

    report: called with each row as it is produced (the runner forwards it to Ray Tune).
    trial_dir: when given, ``config.yaml``, ``curve.csv`` and ``queries.jsonl`` are written there.
    """
    if isinstance(config, dict):
        config = TrialConfig.from_dict(config)
    torch.set_num_threads(1)
    env: Environment = registry.get("environment", config.env).factory()
    rows: list[dict[str, Any]] = []
    queries: list[dict[str, Any]] = []

    def emit(row: dict[str, Any]) -> None:
        rows.append(row)
        if report is not None:
            report(row)

    if trial_dir is not None:
        Path(trial_dir).mkdir(parents=True, exist_ok=True)
        (Path(trial_dir) / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    if config.kind == "references":
        _references(config, env, emit)
    else:
        queries = _elicit(config, env, emit)
    curve = pd.DataFrame(rows, columns=CURVE_COLUMNS)
    if trial_dir is not None:
        curve.to_csv(Path(trial_dir) / "curve.csv", index=False)
        with open(Path(trial_dir) / "queries.jsonl", "w") as fh:
            fh.writelines(json.dumps(q) + "\n" for q in queries)
    return curve


def _references(config: TrialConfig, env: Environment, emit: Reporter) -> None:
    settings = resolve(config, env)
    rngs = _seeds(config.seed)
    refs = reference_values(env)
    offline = load_offline(env, config.dataset, config.seed)
    model = _fit_transitions(env, settings, int(rngs["transitions"].integers(2**31)))(offline)
    learner = registry.get("learner", config.learner).factory(**config.learner_params)
    offline_policy = learner.optimize(
        model, model.objective(base=_true_reward(env, model), transition_coef=-settings.lambda_T),
        seed=config.seed,
    )
    for name, policy in (
        ("pi-star", optimal_policy(env)),
        ("pi-star-offline", offline_policy),
        ("random", random_policy(env)),
    ):
        result = evaluate(env, policy, rngs["evaluation"])
        emit(_row(config, name, False, 0, result.value, result.stderr, refs))


def _elicit(config: TrialConfig, env: Environment, emit: Reporter) -> list[dict[str, Any]]:
    settings = resolve(config, env)
    rngs = _seeds(config.seed)
    strategy_factory = registry.get("strategy", config.strategy).factory
    strategy: ElicitationStrategy = strategy_factory(**config.strategy_params)
    labeller = registry.get("labeller", config.labeller).factory(**config.labeller_params)
    learner = registry.get("learner", config.learner).factory(**config.learner_params)
    refs = reference_values(env)

    offline = load_offline(env, config.dataset, config.seed)
    fit = _fit_transitions(env, settings, int(rngs["transitions"].integers(2**31)))
    rewards = RewardEnsemble(
        env.feature_dim, kind=settings.reward_model, scale=env.r_max,
        seed=int(rngs["rewards"].integers(2**31)),
    )
    oracle = Oracle(env, labeller, config.budget, rngs["oracle"])
    args = (offline, fit(offline), rewards, learner)
    kwargs = dict(featurize=lambda o, a, n: env.features(o, a, n), lambda_T=settings.lambda_T,
                  lambda_R=settings.lambda_R, rng=rngs["strategy"])
    if strategy.online:
        context: ElicitationContext = OnlineContext(*args, env=env.make_for_models(), refit=fit, **kwargs)
    else:
        context = ElicitationContext(*args, **kwargs)

    def checkpoint() -> None:
        policy = context.optimize(strategy.final_objective(context), role="final")
        result = evaluate(env, policy, rngs["evaluation"])
        emit(_row(config, config.strategy, strategy.online, oracle.n_queries, result.value,
                  result.stderr, refs))

    firsts: list[Trajectories] = []
    seconds: list[Trajectories] = []
    labels: list[np.ndarray] = []
    checkpoint()
    round_index = 0
    while oracle.remaining > 0:
        n_pairs = min(settings.batch_size, oracle.remaining)
        pairs = strategy.select(context, n_pairs)
        if not isinstance(pairs, PreferencePairs) or len(pairs) != n_pairs:
            got = f"{len(pairs)} pairs" if isinstance(pairs, PreferencePairs) else type(pairs).__name__
            raise PbrlBenchError(
                f"strategy {config.strategy!r} returned {got}; {n_pairs} PreferencePairs were asked"
            )
        labels.append(oracle.label(pairs, round_index))
        firsts.append(pairs.first)
        seconds.append(pairs.second)
        first = Trajectories.concatenate(firsts)
        second = Trajectories.concatenate(seconds)
        rewards.fit(
            context.features(first), first.mask, context.features(second), second.mask,
            np.concatenate(labels), rngs["bootstrap"],
        )
        context.n_queries = oracle.n_queries
        round_index += 1
        if round_index % config.eval_every == 0 or oracle.remaining == 0:
            checkpoint()
    return oracle.log
