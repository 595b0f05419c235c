"""Suites: YAML files naming experiments; expanded into trial configs.

A suite file::

    name: smoke
    description: one line
    seeds: 2                      # seeds 0..N-1
    strategies: [oprl-uniform, sim-oprl]
    labeller: bradley-terry       # any TrialConfig field may be set here ...
    experiments:
      - env: star-mdp
        budget: 16                # ... and overridden per experiment
      - env: gridworld
        budget: 24
        strategies: [sim-oprl]    # an experiment may name its own strategies
        labellers: [teacher/oracle, teacher/noisy]   # ... and several labellers

Each experiment yields one trial per (strategy, labeller, seed) plus one
``references`` trial per seed. ``labellers`` (instead of ``labeller``) runs every
strategy under each of them; the references then take the ``labeller`` default.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pbrl_bench.api.errors import PbrlBenchError, SuiteError, UnknownNameError
from pbrl_bench.experiment.config import TrialConfig, check_positive_int
from pbrl_bench.experiment.datasets import check_variant
from pbrl_bench.experiment.defaults import setting
from pbrl_bench.run import registry

_TRIAL_FIELDS = {f.name for f in dataclasses.fields(TrialConfig)} - {"seed", "strategy", "kind"}
_LISTS = ("strategies", "labellers")
_SUITE_FIELDS = {"name", "description", "seeds", "experiments", *_LISTS} | _TRIAL_FIELDS
_EXPERIMENT_FIELDS = _TRIAL_FIELDS | set(_LISTS)
MAX_SEEDS = 1000
"""Most seeds a suite (or ``--seeds``) may ask for."""
MAX_DEPTH = 20
"""Deepest nesting of lists and mappings a suite file may have."""


@dataclass(frozen=True)
class Suite:
    """A parsed suite: ``experiments`` are dicts of TrialConfig fields plus ``strategies``."""

    name: str
    description: str
    seeds: int
    experiments: tuple[dict[str, Any], ...]
    path: Path


def _fail(path: Path, where: str, message: str) -> SuiteError:
    return SuiteError(f"{path}: {where}: {message}")


def _check_fields(path: Path, where: str, data: Any, allowed: set[str]) -> None:
    if not isinstance(data, dict):
        raise _fail(path, where, f"expected a mapping, got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            raise _fail(path, where, f"unknown field {key!r} (allowed: {', '.join(sorted(allowed))})")


def _check_depth(path: Path, text: str) -> None:
    """Refuse YAML nested deeper than :data:`MAX_DEPTH`, read as an event stream (which does not
    recurse, unlike building the document)."""
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise _fail(path, f"line {event.start_mark.line + 1}", f"nested deeper than {MAX_DEPTH} levels")
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1


def load_suite(path: Path) -> Suite:
    """Parse and validate one suite file; errors name the file and the field."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        _check_depth(path, text)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "YAML"
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise _fail(path, where, f"not valid YAML ({problem})") from None
    except UnicodeDecodeError as exc:
        raise _fail(path, "YAML", f"not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise SuiteError(f"{path}: cannot read ({exc.strerror or exc})") from None
    _check_fields(path, "top level", data, _SUITE_FIELDS)
    for key in ("name", "experiments"):
        if key not in data:
            raise _fail(path, key, "missing required field")
    for key in ("name", "description"):
        if key in data and (not isinstance(data[key], str) or not data[key].strip() and key == "name"):
            raise _fail(path, key, f"expected a non-empty string, got {type(data[key]).__name__}")
    try:
        seeds = check_positive_int("seeds", data.get("seeds", 1), MAX_SEEDS)
    except PbrlBenchError as exc:
        raise _fail(path, "seeds", str(exc)) from None
    shared = {k: v for k, v in data.items() if k in _TRIAL_FIELDS or k in _LISTS}
    if not isinstance(data["experiments"], list) or not data["experiments"]:
        raise _fail(path, "experiments", "expected a non-empty list of experiments")
    experiments = []
    for i, raw in enumerate(data["experiments"]):
        where = f"experiments[{i}]"
        _check_fields(path, where, raw, _EXPERIMENT_FIELDS)
        experiment = {**shared, **raw}
        for key in ("env", "budget", "strategies"):
            if key not in experiment:
                raise _fail(path, f"{where}.{key}", "missing required field")
        for key, kind in zip(_LISTS, ("strategy", "labeller")):
            names = experiment.get(key, [kind])
            if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
                raise _fail(path, f"{where}.{key}", f"expected a non-empty list of {kind} names")
        if "labellers" in experiment and experiment.get("labeller") is not None:
            raise _fail(path, where, "set labeller or labellers, not both")
        try:
            TrialConfig(strategy="check", seed=0, **{k: v for k, v in experiment.items() if k not in _LISTS})
        except (PbrlBenchError, TypeError) as exc:
            raise _fail(path, where, str(exc)) from None
        experiments.append(experiment)
    return Suite(data["name"], data.get("description", ""), seeds, tuple(experiments), path)


def get_suite(name: str) -> Suite:
    """The installed suite ``name`` (from the ``pbrl_bench_suites`` hook), or the suite file at
    path ``name`` when it ends in ``.yaml`` or ``.yml``."""
    if name.endswith((".yaml", ".yml")) and name not in registry.registry()["suite"]:
        return load_suite(Path(name))
    return load_suite(registry.get("suite", name).factory)


def expand(
    suite: Suite,
    envs: list[str] | None = None,
    strategies: list[str] | None = None,
    seeds: int | None = None,
    budget: int | None = None,
    labeller: str | None = None,
) -> list[TrialConfig]:
    """The suite's trials, with the CLI's overrides.

    envs: keep only these environments' experiments (each must be in the suite).
    strategies: run exactly these (installed) strategies instead of the suite's.
    seeds, budget: override the suite's seed count and every experiment's budget.
    labeller: every trial's labeller (with its default parameters) instead of the suite's
        ``labeller`` or ``labellers``.
    Every plugin name is checked against the registry before anything runs.
    Trials are ordered strategy-major (all seeds' references first), so the
    trials running side by side are mostly different seeds and the later ones
    of a seed reuse its cached transition fit.
    """
    if seeds is not None:
        seeds = check_positive_int("--seeds", seeds, MAX_SEEDS)
    if budget is not None:
        budget = check_positive_int("--budget", budget)
    in_suite = [e["env"] for e in suite.experiments]
    for name in envs or []:
        registry.get("environment", name)
        if name not in in_suite:
            raise UnknownNameError(f"environment in suite {suite.name!r}", name, set(in_suite))
    for name in strategies or []:
        registry.get("strategy", name)
    trials: list[TrialConfig] = []
    for experiment in suite.experiments:
        if envs and experiment["env"] not in envs:
            continue
        fields = {k: v for k, v in experiment.items() if k not in _LISTS}
        if budget is not None:
            fields["budget"] = budget
        labellers: list[str | None] = [fields.get("labeller")]
        if labeller is not None:
            fields["labeller"], fields["labeller_params"] = labeller, {}
            labellers = [labeller]
        elif "labellers" in experiment:
            labellers = experiment["labellers"]
        for teacher in labellers:
            _check_names({**fields, "labeller": teacher})
        names = strategies or experiment["strategies"]
        for name in names:
            _check_params("strategy", name, fields.get("strategy_params") or {})
        n_seeds = seeds or suite.seeds
        references = {**fields, "strategy_params": {}}  # a strategy's parameters do not change them
        trials.extend(
            TrialConfig(strategy="references", kind="references", seed=seed, **references)
            for seed in range(n_seeds)
        )
        trials.extend(TrialConfig(strategy=name, seed=seed, **{**fields, "labeller": teacher})
                      for name in names for teacher in labellers for seed in range(n_seeds))
    unique = {t.trial_id: t for t in reversed(trials)}  # experiments sharing (env, dataset) share references
    return [t for t in trials if unique.get(t.trial_id) is t]


def _check_names(fields: dict[str, Any]) -> None:
    """Every plugin an experiment names (or its environment's defaults name) is installed and fits."""
    from pbrl_bench.experiment.loop import checked_family

    env = registry.environment(fields["env"])
    check_variant(env, fields.get("dataset", "paper"))
    for kind in ("labeller", "learner"):
        name = setting(kind, fields.get(kind), env)
        _check_params(kind, name, fields.get(f"{kind}_params") or {})
    name = setting("transition_model", fields.get("transition_model"), env)
    checked_family(env, name, registry.get("model", name).factory)


def _check_params(kind: str, name: str, params: dict[str, Any]) -> None:
    """The plugin ``name`` is installed and its constructor accepts ``params`` (constructors only
    store their arguments, so this is cheap); a one-line error otherwise."""
    factory = registry.get(kind, name).factory
    try:
        factory(**params)
    except Exception as exc:  # a plugin's own validation: any exception is its refusal
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise PbrlBenchError(
            f"{kind} {name!r} rejects {kind}_params {params!r}: {type(exc).__name__}: {reason}"[:400]
        ) from None
