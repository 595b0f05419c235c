"""The plugin contract: one hook per plugin kind.

Each hook is called once, when the harness first builds its registry (the
first call to :func:`pbrl_bench.environments` and friends, or any CLI
command). Every implementation returns a mapping ``{name: factory}``. A
factory is a class or callable, or a ``"module:attribute"`` string naming one,
which is imported only when the plugin is first used (so listing plugins
imports no learner back-end). Names must be unique across all installed
distributions; a function marked ``@hookimpl`` whose name matches no hook
below is an error.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pluggy

PROJECT = "pbrl_bench"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)
"""Marks a plugin module's hook implementations: ``@pbrl_bench.hookimpl``."""


@hookspec
def pbrl_bench_environments() -> Mapping[str, Any]:
    """Environments: ``{name: factory}``; ``factory()`` is a :class:`pbrl_bench.Environment`."""
    raise NotImplementedError


@hookspec
def pbrl_bench_strategies() -> Mapping[str, Any]:
    """Elicitation strategies: ``{name: factory}``; ``factory(**params)`` is a
    :class:`pbrl_bench.ElicitationStrategy`. The factory's ``online`` attribute
    says whether the strategy is handed the true environment."""
    raise NotImplementedError


@hookspec
def pbrl_bench_labellers() -> Mapping[str, Any]:
    """Labellers: ``{name: factory}``; ``factory(**params)`` is a :class:`pbrl_bench.Labeller`."""
    raise NotImplementedError


@hookspec
def pbrl_bench_learners() -> Mapping[str, Any]:
    """Policy learners: ``{name: factory}``; ``factory(**params)`` is a
    :class:`pbrl_bench.PolicyLearner`."""
    raise NotImplementedError


@hookspec
def pbrl_bench_models() -> Mapping[str, Any]:
    """Model families: ``{name: factory}``; ``factory()`` is a :class:`pbrl_bench.ModelFamily`.
    A trial's ``transition_model`` names one."""
    raise NotImplementedError


@hookspec
def pbrl_bench_suites() -> Mapping[str, Path]:
    """Suites: ``{name: path}`` of a suite YAML file (see :mod:`pbrl_bench.experiment.suite`)."""
    raise NotImplementedError
