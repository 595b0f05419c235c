"""Contract checks of an elicitation-strategy factory, run through short trials unsealed and sealed."""

from __future__ import annotations

import tempfile
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pbrl_bench.api.strategy import ElicitationContext, OnlineContext
from pbrl_bench.api.trajectories import PreferencePairs
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.testing import toy
from pbrl_bench.testing.base import Check, constructor_rule, fail, once, plugin_name, require, run_all
from pbrl_bench.trial.loop import run_trial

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
    require(calls, f"{label}: select() was never called")
    for context, n_pairs, pairs in calls:
        if pairs is _RAISED:
            continue
        require(isinstance(pairs, PreferencePairs),
                 f"{label}: select(context, {n_pairs}) returned {type(pairs).__name__}, "
                 "expected PreferencePairs")
        require(len(pairs) == n_pairs,
                 f"{label}: select(context, {n_pairs}) returned {len(pairs)} pairs, "
                 f"expected exactly {n_pairs}")
        expected = OnlineContext if online else ElicitationContext
        exact = online or not isinstance(context, OnlineContext)
        require(isinstance(context, expected) and exact,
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
    (a strategy draws its randomness from ``context.rng`` only). ``sealable``: a third
    trial, sealed (docs/architecture.md, "Sealed mode"), gives the same curve; where it
    raises, the rule fails with exactly the one line a sealed run records, e.g. for a
    strategy defined in a module that also defines an installed environment.
    ``constructor``: ``factory()`` keeps its ``__init__`` parameters as same-named attributes.
    """
    name = plugin_name(factory)
    label = f"strategy {name!r}"
    online = getattr(factory, "online", None)

    def trial(strategy: Callable, trial_dir: str, sealed: bool = False) -> pd.DataFrame:
        plugins: dict[str, Any] = {"strategy": strategy}
        fields: dict[str, Any] = {"env": env_name}
        if env_name is None:
            from pbrl_bench.testing.chain.environment import toy_plugins

            plugins = toy_plugins(**plugins)
            fields = {"env": toy.NAMES["environment"], "labeller": toy.NAMES["labeller"],
                      "learner": toy.NAMES["learner"], "transition_model": toy.NAMES["model"]}
        config = TrialConfig(strategy=f"check/{name}", budget=budget, seed=seed, batch_size=batch_size, **fields)
        return run_trial(config, trial_dir=trial_dir, plugins=plugins, sealed=sealed)

    def trials() -> list[tuple[pd.DataFrame | Exception, list[str], list[tuple[Any, int, Any]]]]:
        runs = []
        for _ in range(2):
            calls: list[tuple[Any, int, Any]] = []
            with tempfile.TemporaryDirectory(prefix="pbrl-bench-check-") as trial_dir:
                try:
                    curve: pd.DataFrame | Exception = trial(_recording(factory, calls), trial_dir)
                except Exception as exc:  # reported by the trial-runs rule
                    curve = exc
                queries = (Path(trial_dir) / "queries.jsonl").read_text().splitlines() \
                    if (Path(trial_dir) / "queries.jsonl").exists() else []
            runs.append((curve, queries, calls))
        return runs

    runs = once(trials)
    where = env_name or toy.NAMES["environment"]

    def online_flag() -> None:
        require(isinstance(online, bool), f"{label}: class attribute online must be a bool, got {online!r}")

    def select_contract() -> None:
        online_flag()
        _check_select_calls(label, bool(online), runs()[0][2])

    def trial_runs() -> pd.DataFrame:
        online_flag()
        curve = runs()[0][0]
        if isinstance(curve, Exception):
            _check_select_calls(label, bool(online), runs()[0][2])
            raise fail(f"{label}: a {budget}-query trial on {where} raised {type(curve).__name__}: {curve}")
        return curve

    def curve_rule() -> pd.DataFrame:
        curve = trial_runs()
        n_prefs = curve["n_prefs"].to_numpy()
        require(len(curve) > 0, f"{label}: the trial produced an empty curve")
        require((np.diff(n_prefs) >= 0).all(), f"{label}: n_prefs is not non-decreasing: {n_prefs}")
        require(n_prefs[-1] == budget, f"{label}: the curve ends at n_prefs={n_prefs[-1]}, "
                 f"not at the budget {budget}")
        require(np.isfinite(curve["score"].to_numpy(dtype=float)).all(),
                 f"{label}: the curve has non-finite scores")
        require((curve["online"] == online).all(), f"{label}: the curve's online column is not {online}")
        return curve

    def budget_rule() -> None:
        trial_runs()
        logged = runs()[0][1]
        require(len(logged) == budget, f"{label}: the oracle logged {len(logged)} queries, not {budget}")

    def reproducible() -> None:
        (first, q1, _), (second, q2, _) = runs()
        trial_runs()
        require(not isinstance(second, Exception), f"{label}: the second trial with seed {seed} raised {second}")
        differ = [i + 1 for i, (a, b) in enumerate(zip(q1, q2)) if a != b]
        require(not differ and len(q1) == len(q2),
                 f"{label}: two trials with seed {seed} asked different queries "
                 f"(first at query {differ[0] if differ else min(len(q1), len(q2)) + 1}); "
                 "use context.rng for randomness")
        cols = ["n_prefs", "score", "value", "stderr"]
        assert isinstance(first, pd.DataFrame) and isinstance(second, pd.DataFrame)
        require(first[cols].equals(second[cols]),
                 f"{label}: two trials with seed {seed} gave different curves: "
                 f"scores {first['score'].tolist()} vs {second['score'].tolist()}")

    def sealable() -> None:
        curve = trial_runs()
        with tempfile.TemporaryDirectory(prefix="pbrl-bench-check-") as run_folder:  # sealed from the worker
            try:
                sealed = trial(factory, str(Path(run_folder) / "trial"), sealed=True)
            except Exception as exc:
                raise fail(sealed_line(exc)) from exc
        cols = ["n_prefs", "score", "value", "stderr"]
        require(sealed[cols].equals(curve[cols]),
                f"{label}: the trial sealed gave scores {sealed['score'].tolist()}, unsealed "
                f"{curve['score'].tolist()}; a sealed strategy must ask what it asks unsealed")

    def constructor() -> None:
        constructor_rule("strategy", factory)

    yield Check(name, "online-flag", online_flag)
    yield Check(name, "select-contract", select_contract)
    yield Check(name, "trial-runs", trial_runs)
    yield Check(name, "curve", curve_rule)
    yield Check(name, "budget", budget_rule)
    yield Check(name, "reproducible", reproducible)
    yield Check(name, "sealable", sealable)
    yield Check(name, "constructor", constructor)


def sealed_line(exc: BaseException) -> str:
    """The one line a sealed run records for a trial that raised ``exc`` (the last line of its
    traceback: ``trials.csv``'s ``error``)."""
    return traceback.format_exception_only(exc)[-1].strip()


def check_strategy(factory: Callable, env_name: str | None = None, budget: int = 8, seed: int = 0,
                   batch_size: int = 3) -> pd.DataFrame:
    """Run every :func:`strategy_checks` rule; returns the first trial's curve."""
    return run_all(strategy_checks(factory, env_name, budget, seed, batch_size))["curve"]


