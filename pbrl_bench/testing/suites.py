"""Contract checks of a suite file: it expands, and its plugins accept their parameters."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from pbrl_bench.api import registry
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import check_variant
from pbrl_bench.testing.base import Check, fail, once, require, run_all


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
            raise fail(f"suite {path}: {exc}") from exc
        require(trials, f"suite {path}: expands to no trials")
        return trials

    trials = once(expanded)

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
                    raise fail(f"suite {path}: {kind} {name!r} rejects {kind}_params {params!r}: "
                                f"{type(exc).__name__}: {exc}") from exc

    yield Check(Path(path).stem, "expands", trials)
    yield Check(Path(path).stem, "parameters", parameters)


def check_suite(path: str | Path) -> list[TrialConfig]:
    """Run every :func:`suite_checks` rule; returns the expanded trials."""
    return run_all(suite_checks(path))["expands"]


