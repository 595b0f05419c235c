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
``references`` trial per seed (``references: split``: three per seed, one per policy the
references train, so that each fits a trial's time where one whole would not;
``REFERENCE_PARTS``). ``labellers`` (instead of ``labeller``) runs every
strategy under each of them. An experiment may set its own ``seeds``.

A suite may ``include`` other suites, by name, or as a mapping with overrides that
apply to each of the included suite's experiments::

    include:
      - paper-tabular
      - {suite: paper-sepsis, labellers: [bradley-terry], seeds: 3}

Its own top-level fields apply to its own ``experiments`` only (it may have none).
Identical trials of two included suites run once. So do references that differ only in
fields they do not read (budget, batch size, evaluation schedule, skip rule, labeller,
strategy parameters: ``REFERENCES_IGNORE``): the references of (env, dataset, settings,
seed) are one trial, the first experiment's, however many experiments share them.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pbrl_bench.api import registry
from pbrl_bench.api.errors import PbrlBenchError, SuiteError, UnknownNameError
from pbrl_bench.api.references import REFERENCE_PARTS, REFERENCES
from pbrl_bench.experiment.config import DEFAULT_DATASET, TrialConfig, check_positive_int
from pbrl_bench.experiment.datasets import check_variant
from pbrl_bench.experiment.defaults import setting
from pbrl_bench.experiment.readings import HARNESS_READINGS, resolve_readings

_TRIAL_FIELDS = {f.name for f in dataclasses.fields(TrialConfig)} - {"seed", "strategy", "kind"}
_LISTS = ("strategies", "labellers")
_SUITE_FIELDS = {"name", "description", "seeds", "experiments", "include", "references", *_LISTS} | _TRIAL_FIELDS
_EXPERIMENT_FIELDS = _TRIAL_FIELDS | set(_LISTS) | {"seeds", "references"}
_NOT_TRIAL = (*_LISTS, "seeds", "references")
"""Experiment fields that are not TrialConfig fields."""
REFERENCES_LAYOUTS = ("whole", "split")
"""An experiment's ``references``: one trial per seed (``whole``, the default) or one per part."""
MAX_SEEDS = 1000
"""Most seeds a suite (or ``--seeds``) may ask for."""
MAX_DEPTH = 20
"""Deepest nesting of lists and mappings a suite file may have."""


@dataclass(frozen=True)
class Suite:
    """A parsed suite: ``experiments`` are dicts of TrialConfig fields plus ``strategies``;
    ``origins[i]`` names the suite experiment ``i`` comes from: this one's name, or that of the
    suite its ``include`` entry named (however deep the experiment sits below it)."""

    name: str
    description: str
    seeds: int
    experiments: tuple[dict[str, Any], ...]
    path: Path
    origins: tuple[str, ...]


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


def load_suite(path: Path, including: tuple[Path, ...] = ()) -> Suite:
    """Parse and validate one suite file, with the suites it includes; errors name the file and
    the field. ``including``: the files whose ``include`` led here (to refuse a cycle)."""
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
    if "name" not in data:
        raise _fail(path, "name", "missing required field")
    if "experiments" not in data and "include" not in data:
        raise _fail(path, "experiments", "missing required field (or include)")
    for key in ("name", "description"):
        if key in data and (not isinstance(data[key], str) or not data[key].strip() and key == "name"):
            raise _fail(path, key, f"expected a non-empty string, got {type(data[key]).__name__}")
    seeds = _seeds(path, "seeds", data.get("seeds", 1))
    shared = {k: v for k, v in data.items() if k in _TRIAL_FIELDS or k in _LISTS or k == "references"}
    own = data.get("experiments", [])
    if not isinstance(own, list) or "experiments" in data and not own:
        raise _fail(path, "experiments", "expected a non-empty list of experiments")
    experiments = [_experiment(path, f"experiments[{i}]", shared, raw) for i, raw in enumerate(own)]
    origins = [data["name"]] * len(experiments)
    for i, entry in enumerate(_list_of(path, "include", data.get("include", []))):
        included, name = _included(path, f"include[{i}]", entry, (*including, path.resolve()))
        experiments += included
        origins += [name] * len(included)
    return Suite(data["name"], data.get("description", ""), seeds, tuple(experiments), path, tuple(origins))


def _seeds(path: Path, where: str, value: Any) -> int:
    try:
        return check_positive_int("seeds", value, MAX_SEEDS)
    except PbrlBenchError as exc:
        raise _fail(path, where, str(exc)) from None


def _list_of(path: Path, where: str, value: Any) -> list[Any]:
    if not isinstance(value, list):
        raise _fail(path, where, f"expected a list, got {type(value).__name__}")
    return value


def _experiment(path: Path, where: str, base: dict[str, Any], raw: Any) -> dict[str, Any]:
    """One experiment: ``raw`` (the file's entry, checked to be a mapping of known fields first)
    over ``base`` (the suite's shared fields, or the included experiment)."""
    _check_fields(path, where, raw, _EXPERIMENT_FIELDS)
    experiment = {**base, **raw}
    for key in ("env", "budget", "strategies"):
        if key not in experiment:
            raise _fail(path, f"{where}.{key}", "missing required field")
    for key, kind in zip(_LISTS, ("strategy", "labeller")):
        names = experiment.get(key, [kind])
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise _fail(path, f"{where}.{key}", f"expected a non-empty list of {kind} names")
    if "labellers" in experiment and experiment.get("labeller") is not None:
        raise _fail(path, where, "set labeller or labellers, not both")
    if "seeds" in experiment:
        experiment["seeds"] = _seeds(path, f"{where}.seeds", experiment["seeds"])
    if experiment.get("references", "whole") not in REFERENCES_LAYOUTS:
        raise _fail(path, f"{where}.references",
                    f"expected one of {', '.join(REFERENCES_LAYOUTS)}, got {experiment['references']!r}"[:200])
    try:
        TrialConfig(strategy="check", seed=0, **{k: v for k, v in experiment.items() if k not in _NOT_TRIAL})
    except (PbrlBenchError, TypeError) as exc:
        raise _fail(path, where, str(exc)) from None
    return experiment


def _included(path: Path, where: str, entry: Any,
              including: tuple[Path, ...]) -> tuple[list[dict[str, Any]], str]:
    """The experiments of one ``include`` entry (a suite name, or ``{suite: name, **overrides}``),
    each with the overrides and the included suite's seeds (unless overridden), and the
    included suite's name."""
    overrides = dict(entry) if isinstance(entry, dict) else {"suite": entry}
    name = overrides.pop("suite", None)
    if not isinstance(name, str):
        raise _fail(path, where, "expected a suite name, or a mapping with 'suite: NAME' and overrides")
    _check_fields(path, where, overrides, _EXPERIMENT_FIELDS)
    try:
        file = _suite_path(name)
    except UnknownNameError as exc:
        raise _fail(path, where, str(exc)) from None
    if file.resolve() in including:
        chain = ", ".join(p.name for p in including)
        raise _fail(path, where, f"suite {name!r} includes itself (through {chain})")
    included = load_suite(file, including)
    experiments = []
    for i, experiment in enumerate(included.experiments):
        merged = {"seeds": included.seeds, **experiment}
        if "labeller" in overrides:
            merged.pop("labellers", None)
        if "labellers" in overrides:
            merged.pop("labeller", None)
        experiments.append(_experiment(path, f"{where} ({name} experiment {i})", merged, overrides))
    return experiments, included.name


def _suite_path(name: str) -> Path:
    """The file of the installed suite ``name``, or ``name`` itself when it is a YAML path."""
    if name.endswith((".yaml", ".yml")) and name not in registry.registry()["suite"]:
        return Path(name)
    return Path(registry.get("suite", name).factory)


def get_suite(name: str) -> Suite:
    """The installed suite ``name`` (from the ``pbrl_bench_suites`` hook), or the suite file at
    path ``name`` when it ends in ``.yaml`` or ``.yml``."""
    return load_suite(_suite_path(name))


def expand(
    suite: Suite,
    envs: list[str] | None = None,
    strategies: list[str] | None = None,
    seeds: int | None = None,
    budget: int | None = None,
    labeller: str | None = None,
    readings: dict[str, str] | None = None,
    settings: dict[str, str] | None = None,
    check: bool = True,
    datasets: list[str] | None = None,
) -> list[TrialConfig]:
    """The suite's trials, with the CLI's overrides (:func:`expand_with_origins` without the
    origins)."""
    return [trial for trial, _ in expand_with_origins(suite, envs, strategies, seeds, budget, labeller, readings,
                                                      settings, check, datasets)]


def expand_with_origins(
    suite: Suite,
    envs: list[str] | None = None,
    strategies: list[str] | None = None,
    seeds: int | None = None,
    budget: int | None = None,
    labeller: str | None = None,
    readings: dict[str, str] | None = None,
    settings: dict[str, str] | None = None,
    check: bool = True,
    datasets: list[str] | None = None,
) -> list[tuple[TrialConfig, str]]:
    """The suite's trials, with the CLI's overrides, each with the name of the (included) suite
    whose experiment gave it (``Suite.origins``; a trial two included suites share counts for
    the first).

    envs: keep only these environments' experiments (each must be in the suite).
    strategies: run exactly these (installed) strategies instead of the suite's.
    seeds, budget: override the suite's seed count and every experiment's budget.
    labeller: every trial's labeller (with its default parameters) instead of the suite's
        ``labeller`` or ``labellers``.
    readings: readings the trials take, over the suite's (``--reading NAME=VALUE``): the harness's
        in every trial, an environment's in the trials of the environments that offer it (one
        that no environment of the run offers is an error).
    settings: trial settings every trial takes instead of the suite's or the environment's
        default, among :data:`OVERRIDDEN`: ``termination`` (``run --termination``), ``learner``
        (``run --learner``, with its default parameters).
    Every plugin name, and every reading, is checked against the registry before anything runs;
    ``check=False`` leaves out the checks of each experiment's plugins and their parameters (which
    import the model families), for counting a suite's trials.
    datasets: keep only the experiments on these datasets (each must be one of the kept
        experiments'; ``run --dataset``), e.g. a suite's cheapest dataset for all its seeds first.
    Trials are ordered strategy-major (all seeds' references first), so the
    trials running side by side are mostly different seeds and the later ones
    of a seed reuse its cached transition fit.
    """
    if seeds is not None:
        seeds = check_positive_int("--seeds", seeds, MAX_SEEDS)
    if budget is not None:
        budget = check_positive_int("--budget", budget)
    for name in settings or {}:
        if name not in OVERRIDDEN:
            raise PbrlBenchError(f"a run can override the settings {', '.join(OVERRIDDEN)}, not {name!r}")
    in_suite = [e["env"] for e in suite.experiments]
    for name in envs or []:
        registry.get("environment", name)
        if name not in in_suite:
            raise UnknownNameError(f"environment in suite {suite.name!r}", name, set(in_suite))
    kept_datasets = [e.get("dataset", DEFAULT_DATASET) for e in suite.experiments if not envs or e["env"] in envs]
    for name in datasets or []:
        if name not in kept_datasets:
            raise UnknownNameError(f"dataset in suite {suite.name!r}"
                                   + (f" on {', '.join(envs)}" if envs else ""), name, set(kept_datasets))
    for name in strategies or []:
        registry.get("strategy", name)
    if readings:  # the environments are made only to learn which readings they offer
        kept_envs = [e for e in in_suite if not envs or e in envs]
        offered = set(HARNESS_READINGS).union(*(registry.environment(e).readings for e in kept_envs))
        for name in readings:
            if name not in offered:
                raise PbrlBenchError(f"unknown reading {name!r} for the environments of this run "
                                     f"({', '.join(dict.fromkeys(kept_envs))}); "
                                     f"readings: {', '.join(sorted(offered))}")
    trials: list[tuple[TrialConfig, str]] = []
    for experiment, origin in zip(suite.experiments, suite.origins, strict=True):
        if (envs and experiment["env"] not in envs
                or datasets and experiment.get("dataset", DEFAULT_DATASET) not in datasets):
            continue
        fields = {k: v for k, v in experiment.items() if k not in _NOT_TRIAL}
        if budget is not None:
            fields["budget"] = budget
        for name, value in (settings or {}).items():
            fields[name] = value
            if name == "learner":
                fields["learner_params"] = {}
        if readings:
            own = set(HARNESS_READINGS) | set(registry.environment(experiment["env"]).readings)
            fields["readings"] = {**(fields.get("readings") or {}),
                                  **{k: v for k, v in readings.items() if k in own}}
        labellers: list[str | None] = [fields.get("labeller")]
        if labeller is not None:
            fields["labeller"], fields["labeller_params"] = labeller, {}
            labellers = [labeller]
        elif "labellers" in experiment:
            labellers = experiment["labellers"]
        names = strategies or experiment["strategies"]
        if check:
            for teacher in labellers:
                _check_names({**fields, "labeller": teacher})
            for name in names:
                _check_params("strategy", name, fields.get("strategy_params") or {})
        n_seeds = seeds or experiment.get("seeds", suite.seeds)
        references = {**fields, "strategy_params": {}}  # a strategy's parameters do not change them
        parts = REFERENCE_PARTS if experiment.get("references") == "split" else (REFERENCES,)
        trials.extend(
            (TrialConfig(strategy=part, kind=REFERENCES, seed=seed, **references), origin)
            for seed in range(n_seeds) for part in parts
        )
        trials.extend((TrialConfig(strategy=name, seed=seed, **{**fields, "labeller": teacher}), origin)
                      for name in names for teacher in labellers for seed in range(n_seeds))
    kept, seen = [], set()
    for trial, origin in trials:  # the first of identical trials, and of references that compute the same
        key = _references_key(trial) if trial.kind == "references" else trial.trial_id
        if key not in seen:
            seen.add(key)
            kept.append((trial, origin))
    return kept


OVERRIDDEN = ("termination", "learner")
"""Trial settings a run may set for every trial (``run --termination``, ``run --learner``)."""

REFERENCES_IGNORE: dict[str, Any] = {
    "budget": 0, "labeller": None, "batch_size": None, "eval_every": 1, "eval_pairs": None, "count_skips": None,
    "strategy_params": {}, "labeller_params": {},
}
"""Trial fields a references trial does not read: two that differ only in these compute the same."""


def _references_key(trial: TrialConfig) -> str:
    return json.dumps({**trial.to_dict(), **REFERENCES_IGNORE}, sort_keys=True)


def _check_names(fields: dict[str, Any]) -> None:
    """Every plugin an experiment names (or its environment's defaults name) is installed and fits."""
    from pbrl_bench.experiment.families import checked_family

    env = registry.environment(fields["env"])
    check_variant(env, fields.get("dataset", "paper"))
    readings = fields.get("readings") or {}
    if not isinstance(readings, dict):
        raise PbrlBenchError(f"readings must be a mapping of reading names to values, got {readings!r}"[:200])
    resolve_readings(readings, env)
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
