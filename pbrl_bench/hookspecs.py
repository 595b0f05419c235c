"""The plugin contract: one hook per plugin kind.

Each hook is called once, when the harness first builds its registry (the
first call to :func:`pbrl_bench.environments` and friends, or any CLI
command). Every implementation returns a mapping ``{name: factory}``; a
factory is a zero-argument-constructible class (or callable) whose instance
satisfies the matching base class. Names must be unique across all installed
distributions.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import pluggy

hookspec = pluggy.HookspecMarker("pbrl_bench")


@hookspec
def pbrl_bench_environments() -> Mapping[str, Callable]:
    """Environments: ``{name: factory}``; ``factory()`` is a :class:`pbrl_bench.Environment`."""


@hookspec
def pbrl_bench_strategies() -> Mapping[str, Callable]:
    """Elicitation strategies: ``{name: factory}``; ``factory(**params)`` is a
    :class:`pbrl_bench.ElicitationStrategy`. The factory's ``online`` attribute
    says whether the strategy is handed the true environment."""


@hookspec
def pbrl_bench_labellers() -> Mapping[str, Callable]:
    """Labellers: ``{name: factory}``; ``factory(**params)`` is a :class:`pbrl_bench.Labeller`."""


@hookspec
def pbrl_bench_learners() -> Mapping[str, Callable]:
    """Policy learners: ``{name: factory}``; ``factory(**params)`` is a
    :class:`pbrl_bench.PolicyLearner`."""


@hookspec
def pbrl_bench_suites() -> Mapping[str, Path]:
    """Suites: ``{name: path}`` of a suite YAML file (see :mod:`pbrl_bench.suite`)."""
