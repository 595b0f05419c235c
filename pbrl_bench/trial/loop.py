"""One trial in-process: the elicitation loop (paper Algorithm 3; docs/architecture.md)."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
import yaml

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.labeller import skipped
from pbrl_bench.api.learner import PolicyLearner
from pbrl_bench.api.model import Featurizer, LearnedModel
from pbrl_bench.api.objective import TrueReward
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.references import REFERENCE_PARTS, REFERENCE_ROWS, REFERENCES
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.experiment.accuracy import AccuracyProbe
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.context import ContextParts, TrialOnlineContext
from pbrl_bench.experiment.datasets import data_dir, load_offline
from pbrl_bench.experiment.defaults import Settings, resolve
from pbrl_bench.experiment.evaluation import (
    Evaluation,
    ReferenceValues,
    evaluate,
    optimal_policy,
    random_policy,
    reference_values,
)
from pbrl_bench.experiment.families import checked_family, model_spec
from pbrl_bench.experiment.oracle import Oracle
from pbrl_bench.experiment.readings import describe, resolve_readings
from pbrl_bench.experiment.strategy_side import SideParts, StrategySide
from pbrl_bench.mdp.rollout import rollout_gym
from pbrl_bench.models.allocator import keep_freed_memory
from pbrl_bench.models.enumerable import EnumerableTableModel
from pbrl_bench.models.reward import RewardEnsemble
from pbrl_bench.sealed.session import SealedSide, open_side

log = logging.getLogger(__name__)

CURVE_COLUMNS = [
    "env", "dataset", "strategy", "labeller", "learner", "lambda_T", "lambda_R", "reward_model",
    "termination", "readings", "seed", "online", "sealed", "n_prefs", "score", "value", "stderr",
    "transition_accuracy", "preference_accuracy",
]
Reporter = Callable[[dict[str, Any]], None]
TransitionFit = Callable[[Trajectories, "LearnedModel | None"], LearnedModel]
PLUGIN_KINDS = ("environment", "strategy", "labeller", "learner", "model")


@dataclass(frozen=True)
class Plugins:
    """The factories of one trial: looked up by the config's names, or supplied directly."""

    env: Environment
    settings: Settings
    factories: Mapping[str, Any]
    readings: Mapping[str, str]

    @staticmethod
    def of(config: TrialConfig, supplied: Mapping[str, Any] | None = None) -> Plugins:
        supplied = dict(supplied or {})
        unknown = set(supplied) - set(PLUGIN_KINDS)
        if unknown:
            raise PbrlBenchError(f"plugins: unknown kind {sorted(unknown)[0]!r}; "
                                 f"allowed: {', '.join(PLUGIN_KINDS)}")
        if "environment" in supplied:
            env = supplied["environment"]()
            env.name = config.env
        else:
            env = registry.environment(config.env)
        readings = resolve_readings(config.readings, env)
        settings = resolve(config, env)
        names = {"strategy": config.strategy, "labeller": settings.labeller, "learner": settings.learner,
                 "model": settings.transition_model}
        factories = {}
        for kind, name in names.items():
            if kind in supplied:
                factories[kind] = supplied[kind]
            elif not (kind == "strategy" and config.kind == "references"):
                factories[kind] = registry.get(kind, name).factory
        return Plugins(env, settings, factories, readings)


def _seeds(seed: int) -> dict[str, np.random.Generator]:
    """Independent streams per role, all derived from the trial seed."""
    roles = ("transitions", "rewards", "bootstrap", "strategy", "oracle", "evaluation", "final", "accuracy")
    children = np.random.SeedSequence(seed).spawn(len(roles))
    return {role: np.random.default_rng(child) for role, child in zip(roles, children)}


def _fit_transitions(plugins: Plugins, seed: int, absorbing: bool = False,
                     featurize: Featurizer | None = None) -> TransitionFit:
    """A fit function ``(data, previous) -> learned model`` of the trial's model family.

    The first fit (``previous`` None) may be cached beside the datasets; refits
    on growing data (PbOP) are handed the previous model to continue from.
    absorbing: return each fit with its terminal states absorbing (``termination: absorb``;
    enumerable models only, else a one-line error). featurize: the models' features (default
    ``env.features``; sealed trials give ``env.featurizer()``, which a worker can hold).
    """
    env, name = plugins.env, plugins.settings.transition_model
    family = checked_family(env, name, plugins.factories["model"])
    spec, cache = model_spec(env, featurize), data_dir() / "models"

    def fit(data: Trajectories, previous: LearnedModel | None = None) -> LearnedModel:
        model = family.fit(data, spec, seed, previous=previous, cache_dir=cache)
        if not absorbing:
            return model
        if not isinstance(model, EnumerableTableModel):
            raise PbrlBenchError(f"termination 'absorb' needs a tabulated (enumerable) model; transition_model "
                                 f"{name!r} gives {type(model).__name__} (use termination 'end')")
        return model.absorbing()

    return fit


def _true_reward(env: Environment) -> TrueReward:
    """The true reward as a learned model's ``base`` (the ``pi-star-offline`` reference)."""
    mdp = env.tabular_mdp()

    def step(obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        if env.time_dependent_reward:
            return env.reward(obs, actions, next_obs, t=t)
        return env.reward(obs, actions, next_obs)

    return TrueReward(step=step, table=None if mdp is None else mdp.R)


def _row(config: TrialConfig, plugins: Plugins, strategy: str, online: bool, sealed: bool, n_prefs: int,
         value: float, stderr: float, refs: ReferenceValues) -> dict[str, Any]:
    settings = plugins.settings
    return {
        "env": config.env, "dataset": config.dataset, "strategy": strategy,
        "labeller": settings.labeller, "learner": settings.learner, "lambda_T": settings.lambda_T,
        "lambda_R": settings.lambda_R, "reward_model": settings.reward_model,
        "termination": settings.termination, "readings": describe(plugins.readings), "seed": config.seed,
        "online": online, "sealed": sealed, "n_prefs": n_prefs, "score": refs.score(value),
        "value": value, "stderr": stderr, "transition_accuracy": np.nan, "preference_accuracy": np.nan,
    }


def run_trial(
    config: TrialConfig | dict[str, Any],
    trial_dir: str | Path | None = None,
    report: Reporter | None = None,
    plugins: Mapping[str, Any] | None = None,
    sealed: bool = False,
    run_folder: str | Path | None = None,
) -> pd.DataFrame:
    """Run one trial and return its curve (one row per checkpoint, ``CURVE_COLUMNS``).

    report: called with each row as it is produced (the runner forwards it to Ray Tune).
    trial_dir: when given, ``config.yaml``, ``curve.csv`` and ``queries.jsonl`` are written there.
    plugins: ``{kind: factory}`` used instead of the registry's plugin of the config's name
        (kinds ``PLUGIN_KINDS``); the registry is never modified.
    sealed: run the strategy in a sealed worker (docs/architecture.md, "Sealed mode"); the
        ``run`` and ``elicit`` commands do by default. run_folder: a folder the worker may not
        read (default: ``trial_dir``'s parent, which holds the other trials).
    """
    if isinstance(config, dict):
        config = TrialConfig.from_dict(config)
    torch.set_num_threads(1)
    keep_freed_memory()
    resolved = Plugins.of(config, plugins)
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
        _references(config, resolved, emit, sealed)
    else:
        if run_folder is None and trial_dir is not None:
            run_folder = Path(trial_dir).resolve().parent
        queries = _elicit(config, resolved, emit, sealed, None if run_folder is None else Path(run_folder))
    curve = pd.DataFrame(rows, columns=CURVE_COLUMNS)
    if trial_dir is not None:
        curve.to_csv(Path(trial_dir) / "curve.csv", index=False)
        with open(Path(trial_dir) / "queries.jsonl", "w") as fh:
            fh.writelines(json.dumps({**q, "sealed": sealed}) + "\n" for q in queries)
    return curve


def _zero_reward(env: Environment) -> TrueReward:
    """A reward of 0 everywhere: ``pessimism-only`` plans for ``−λ_T·u_T`` alone, to show what the
    penalty does before any preference; ``zero-reward`` is paid nothing at all, to show what the
    learner's own regularisation (``td3-bc``'s behaviour cloning) gives with no reward."""
    mdp = env.tabular_mdp()

    def step(obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(t), float)

    return TrueReward(step=step, table=None if mdp is None else np.zeros(mdp.R.shape[:2]))


def _learner(config: TrialConfig, plugins: Plugins, model: LearnedModel) -> PolicyLearner:
    """The trial's learner, checked to accept ``model`` (one line naming both otherwise)."""
    learner: PolicyLearner = plugins.factories["learner"](**config.learner_params)
    learner.check_model(model, plugins.settings.learner)
    return learner


def _references(config: TrialConfig, plugins: Plugins, emit: Reporter, sealed: bool) -> None:
    env, settings = plugins.env, plugins.settings
    rngs = _seeds(config.seed)
    refs = reference_values(env)
    fit = _fit_transitions(plugins, int(rngs["transitions"].integers(2**31)))
    model = fit(load_offline(env, config.dataset, config.seed), None)
    learner = _learner(config, plugins, model)
    zero = _zero_reward(env)
    objectives = {"pi-star-offline": lambda: model.objective(base=_true_reward(env),
                                                             transition_coef=-settings.lambda_T),
                  "pessimism-only": lambda: model.objective(base=zero, transition_coef=-settings.lambda_T),
                  "zero-reward": lambda: model.objective(base=zero)}
    rows = REFERENCE_ROWS if config.strategy == REFERENCES else REFERENCE_PARTS[config.strategy]
    learned = {name: learner.optimize(model, objectives[name](), seed=config.seed)
               for name in objectives if name in rows}
    declared = env.reference_returns() is not None  # then pi-star and random are those values
    for name in rows:
        policy: Policy | None
        if name in learned:
            policy = learned[name]
        elif name == "pi-star":
            policy = None if declared else optimal_policy(env)
        else:
            policy = None if declared else random_policy(env)
        if policy is None:
            result = Evaluation(refs.optimal if name == "pi-star" else refs.random)
        else:
            result = evaluate(env, policy, rngs["evaluation"])
        emit(_row(config, plugins, name, False, sealed, 0, result.value, result.stderr, refs))


def _elicit(config: TrialConfig, plugins: Plugins, emit: Reporter, sealed: bool,
            run_folder: Path | None) -> list[dict[str, Any]]:
    env, settings = plugins.env, plugins.settings
    rngs = _seeds(config.seed)
    labeller = plugins.factories["labeller"](**config.labeller_params)
    refs = reference_values(env)

    offline = load_offline(env, config.dataset, config.seed)
    absorbing = settings.termination == "absorb"
    featurize = env.featurizer() if sealed else (lambda o, a, n: env.features(o, a, n))
    fit = _fit_transitions(plugins, int(rngs["transitions"].integers(2**31)), absorbing, featurize)
    model = fit(offline, None)
    learner = _learner(config, plugins, model)
    rewards = RewardEnsemble(
        env.feature_dim, kind=settings.reward_model, scale=env.r_max,  # type: ignore[arg-type]
        seed=int(rngs["rewards"].integers(2**31)),
    )
    oracle = Oracle(env, labeller, config.budget, rngs["oracle"], count_skips=settings.count_skips,
                    references=(refs.random, refs.optimal), cut=plugins.readings["oracle_cut"])
    queryable = offline if env.query_length is None else offline.segments(env.query_length)
    parts = SideParts(plugins.factories["strategy"], config.strategy_params,
                      ContextParts(queryable, model, rewards, learner, featurize, settings.lambda_T,
                                   settings.lambda_R, rngs["strategy"], absorbing, env.query_length,
                                   plugins.readings["selection"]),
                      rngs["bootstrap"], rngs["final"])
    side = _sealed_side(config, plugins, run_folder, parts, fit) if sealed else _side(plugins, parts, fit)
    probe = AccuracyProbe.of(env, rngs["accuracy"], absorbing)
    try:
        return _rounds(config, plugins, side, oracle, refs, emit, rngs["evaluation"], sealed, absorbing, probe)
    finally:
        if isinstance(side, SealedSide):
            side.close()


def _side(plugins: Plugins, parts: SideParts, fit: TransitionFit) -> StrategySide:
    """The strategy and its context in this process (unsealed)."""
    return parts.build(lambda context: TrialOnlineContext(context, plugins.env.make_for_models(), fit))


def _sealed_side(config: TrialConfig, plugins: Plugins, run_folder: Path | None, parts: SideParts,
                 fit: TransitionFit) -> SealedSide:
    """The strategy and its context in a sealed worker (``pbrl_bench/sealed/``); an online
    strategy's rollouts in the true environment and its transition refits are answered here."""
    env = plugins.env
    held: dict[str, Any] = {"model": parts.context.model}

    def rollout(policy: Policy, n: int, rng: np.random.Generator) -> Trajectories:
        if "env" not in held:
            held["env"] = env.make_for_models()
        return rollout_gym([held["env"]], policy, n, env.query_length or env.horizon, rng)

    def refit(data: Trajectories) -> LearnedModel:
        held["model"] = fit(data, held["model"])
        return held["model"]

    return open_side(config.strategy, env, run_folder, parts, {"rollout": rollout, "refit": refit},
                     lambda: held["model"])


def _rounds(config: TrialConfig, plugins: Plugins, side: StrategySide | SealedSide, oracle: Oracle,
            refs: ReferenceValues, emit: Reporter, evaluation: np.random.Generator, sealed: bool,
            absorbing: bool, probe: AccuracyProbe | None) -> list[dict[str, Any]]:
    """Ask, label and refit until the budget is spent, evaluating at each checkpoint (``preview``:
    see :meth:`StrategySide.policy`) and, with a ``probe``, measuring the models' accuracy there;
    ``side`` is a :class:`StrategySide` or its sealed handle. Returns the oracle's query log."""
    env, settings = plugins.env, plugins.settings

    chosen: list[float] = []  # u_P of the pairs asked since the last checkpoint, where the strategy gives it

    def checkpoint(preview: bool = False) -> None:
        result = evaluate(env, side.policy(preview), evaluation)
        row = _row(config, plugins, config.strategy, side.online, sealed, oracle.n_queries, result.value,
                   result.stderr, refs)
        if probe is not None:
            row["transition_accuracy"] = probe.transitions(side.model())
            row["preference_accuracy"] = probe.preferences(side.returns)
        if chosen:  # reported (run --log tensorboard), not a curve column
            row["u_P"] = float(np.mean(chosen))
            chosen.clear()
        emit(row)

    labels: list[np.ndarray] = []

    def label(pairs: PreferencePairs, round_index: int) -> None:
        """Label ``pairs`` and hand them, as far as the labels judged them, to the reward fits."""
        labels.append(oracle.label(pairs, round_index))
        side.add(pairs, oracle.scored(pairs, absorbing), labels[-1], oracle.n_queries)

    checkpoint()
    round_index = 0
    while oracle.remaining > 0:
        n_pairs = min(settings.batch_size, oracle.remaining)
        pairs = side.select(n_pairs)
        if not isinstance(pairs, PreferencePairs) or len(pairs) != n_pairs:
            got = f"{len(pairs)} pairs" if isinstance(pairs, PreferencePairs) else type(pairs).__name__
            raise PbrlBenchError(
                f"strategy {config.strategy!r} returned {got}; {n_pairs} PreferencePairs were asked"
            )
        if "u_P" in pairs.reasons:
            chosen.extend(np.asarray(pairs.reasons["u_P"], dtype=float).tolist())
        chunks = ([np.arange(n_pairs)] if config.eval_pairs is None
                  else eval_chunks(oracle.n_queries, n_pairs, config.eval_pairs))
        batch_start = len(labels)
        for i, chunk in enumerate(chunks):
            label(pairs.take(chunk), round_index)
            batch_answered = not all(skipped(b).all() for b in labels[batch_start:])
            if i < len(chunks) - 1:
                if config.eval_pairs is not None and oracle.n_queries % config.eval_pairs == 0:
                    checkpoint(preview=batch_answered)
                continue
            if batch_answered:  # a batch of skips leaves the reward fit as it was
                side.refit()
            round_index += 1
            if config.eval_pairs is None:
                due = round_index % config.eval_every == 0
            else:
                due = oracle.n_queries % config.eval_pairs == 0
            if due or oracle.remaining == 0:
                checkpoint()
    return oracle.log


def eval_chunks(done: int, n_pairs: int, every: int) -> list[np.ndarray]:
    """Indices of a batch of ``n_pairs`` split where the query count, ``done`` before the batch,
    crosses a multiple of ``every`` (``eval_pairs``): the loop refits and evaluates at each cut."""
    cuts = [k - done for k in range(every * (done // every + 1), done + n_pairs, every)]
    return np.split(np.arange(n_pairs), cuts)
