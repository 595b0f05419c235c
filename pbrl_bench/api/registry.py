"""Plugin discovery through pluggy and the ``pbrl_bench`` entry-point group (it depends only on
``api.hooks`` and ``api.errors``, so every layer above the contracts may look plugins up).

Each installed distribution's entry points in the group are loaded as pluggy
plugins; where each came from (distribution and version) is kept beside the
registry. Factories given as ``"module:attribute"`` strings are imported on
first use.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import importlib.metadata
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Generic, Literal, TypeVar, overload

import pluggy

from pbrl_bench.api import hooks
from pbrl_bench.api.errors import DuplicatePluginError, PbrlBenchError, UnknownNameError
from pbrl_bench.api.references import RESERVED_STRATEGY_NAMES

if TYPE_CHECKING:  # the contracts, as types only: a listing imports none of them
    from pbrl_bench.api.environment import Environment
    from pbrl_bench.api.labeller import Labeller
    from pbrl_bench.api.learner import PolicyLearner
    from pbrl_bench.api.model import ModelFamily
    from pbrl_bench.api.strategy import ElicitationStrategy

EnvironmentFactory = Callable[[], "Environment"]
"""An environment plugin: called with no argument, an :class:`~pbrl_bench.Environment`."""
StrategyFactory = Callable[..., "ElicitationStrategy"]
"""A strategy plugin: called with a suite's ``strategy_params``, an :class:`~pbrl_bench.ElicitationStrategy`."""
LabellerFactory = Callable[..., "Labeller"]
"""A labeller plugin: called with its parameters, a :class:`~pbrl_bench.Labeller`."""
LearnerFactory = Callable[..., "PolicyLearner"]
"""A learner plugin: called with its parameters, a :class:`~pbrl_bench.PolicyLearner`."""
ModelFamilyFactory = Callable[..., "ModelFamily"]
"""A model-family plugin: called with its parameters, a :class:`~pbrl_bench.ModelFamily`."""
F = TypeVar("F")

KINDS = ("environment", "strategy", "labeller", "learner", "model", "suite")
HOOKS = {
    "environment": "pbrl_bench_environments",
    "strategy": "pbrl_bench_strategies",
    "labeller": "pbrl_bench_labellers",
    "learner": "pbrl_bench_learners",
    "model": "pbrl_bench_models",
    "suite": "pbrl_bench_suites",
}


@dataclass(frozen=True)
class Origin:
    """Where a plugin module came from: its distribution, version and module name."""

    distribution: str
    version: str
    module: str


@dataclass(frozen=True)
class PluginInfo(Generic[F]):
    """One registered plugin: its kind, name, factory (or ``"module:attribute"``) and origin;
    ``F`` is its kind's factory type (:data:`StrategyFactory` …, a suite's YAML ``Path``)."""

    kind: str
    name: str
    target: F | str
    origin: Origin
    _loaded: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def distribution(self) -> str:
        return self.origin.distribution

    @property
    def version(self) -> str:
        return self.origin.version

    @property
    def factory(self) -> F:
        """The factory, imported on first access when ``target`` is a string."""
        if "factory" not in self._loaded:
            self._loaded["factory"] = self._resolve()
        factory: F = self._loaded["factory"]
        return factory

    def _resolve(self) -> F:
        if not isinstance(self.target, str):
            return self.target
        module_name, _, attribute = self.target.partition(":")
        try:
            resolved: F = getattr(importlib.import_module(module_name), attribute)
            return resolved
        except (ImportError, AttributeError) as exc:
            raise PbrlBenchError(
                f"{self.kind} {self.name!r} of {self.distribution}: cannot load {self.target!r} ({exc})"
            ) from None


Registry = dict[str, dict[str, PluginInfo[Any]]]


def _check_hook_names(pm: pluggy.PluginManager, origins: Mapping[int, Origin]) -> None:
    """A ``@hookimpl`` whose name matches no hook specification is an error naming its module
    (pluggy's ``check_pending``, reworded as one line with the closest hook)."""
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        pending = str(exc)
    else:
        return
    known = sorted(HOOKS.values())
    for name, caller in vars(pm.hook).items():
        if not isinstance(caller, pluggy.HookCaller) or caller.spec is not None:
            continue
        for impl in caller.get_hookimpls():
            origin = origins.get(id(impl.plugin))
            module = origin.module if origin else getattr(impl.plugin, "__name__", repr(impl.plugin))
            close = difflib.get_close_matches(name, known, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise PbrlBenchError(
                f"plugin module {module}: hook {name!r} matches no hook specification{hint}; "
                f"known hooks: {', '.join(known)}"
            )
    raise PbrlBenchError(pending)


def _check_name(kind: str, name: Any, origin: Origin) -> None:
    """A plugin name is a non-empty printable string without surrounding whitespace; any such name
    works everywhere (file names take it through ``experiment.config.file_name``), except that a
    strategy takes none of :data:`~pbrl_bench.api.references.RESERVED_STRATEGY_NAMES`."""
    if not isinstance(name, str) or not name or not name.isprintable() or name.strip() != name:
        raise PbrlBenchError(
            f"plugin module {origin.module}: {kind} name {name!r} is not allowed; a name must be a "
            "non-empty printable string without leading or trailing spaces"
        )
    if kind == "strategy" and name in RESERVED_STRATEGY_NAMES:
        raise PbrlBenchError(
            f"plugin module {origin.module}: strategy name {name!r} is reserved for the reference "
            f"rows; reserved: {', '.join(RESERVED_STRATEGY_NAMES)}"
        )


def build_registry(pm: pluggy.PluginManager, origins: Mapping[int, Origin]) -> Registry:
    """Call every hook of ``pm`` and index the results by kind and name.

    ``origins`` maps ``id(plugin module)`` to its :class:`Origin`. Raises
    :class:`DuplicatePluginError` naming both distributions when two plugins
    register the same name for one kind.
    """
    _check_hook_names(pm, origins)
    registry: Registry = {kind: {} for kind in KINDS}
    for kind, hook_name in HOOKS.items():
        for impl in getattr(pm.hook, hook_name).get_hookimpls():
            origin = origins.get(id(impl.plugin)) or Origin(
                getattr(impl.plugin, "__name__", repr(impl.plugin)), "unknown",
                getattr(impl.plugin, "__name__", repr(impl.plugin)),
            )
            provided = impl.function() or {}
            if not isinstance(provided, Mapping):
                raise PbrlBenchError(f"plugin module {origin.module}: {hook_name}() must return a "
                                     f"mapping {{name: factory}}, got {type(provided).__name__}")
            for name, target in provided.items():
                _check_name(kind, name, origin)
                if name in registry[kind]:
                    other = registry[kind][name]
                    raise DuplicatePluginError(
                        f"{kind} {name!r} is registered by both {other.distribution!r} "
                        f"and {origin.distribution!r}; uninstall one of them"
                    )
                registry[kind][name] = PluginInfo(kind, name, target, origin)
    return registry


def plugin_manager() -> tuple[pluggy.PluginManager, dict[int, Origin]]:
    """A fresh manager with every installed ``pbrl_bench`` entry point loaded, and their origins.

    Entry points are registered per distribution, so two distributions may
    both name an entry point ``strategies`` (pluggy's own
    ``load_setuptools_entrypoints`` would keep only one of them).
    """
    pm = pluggy.PluginManager(hooks.PROJECT)
    pm.add_hookspecs(hooks)
    origins: dict[int, Origin] = {}
    seen = set()
    for dist in importlib.metadata.distributions():
        dist_name = dist.metadata["name"]
        for ep in dist.entry_points:
            if ep.group != hooks.PROJECT or (dist_name, ep.name) in seen:
                continue
            seen.add((dist_name, ep.name))
            try:
                module = ep.load()
            except Exception as exc:  # an uninstallable plugin is bad input, not a crash
                raise PbrlBenchError(
                    f"entry point {ep.name!r} of {dist_name}: cannot import {ep.value} "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            origins[id(module)] = Origin(dist_name, dist.version, ep.value)
            pm.register(module, name=f"{dist_name}/{ep.name}")
    return pm, origins


@functools.cache
def registry() -> Registry:
    """The process-wide registry (built once, on first use)."""
    return build_registry(*plugin_manager())


@overload
def get(kind: Literal["environment"], name: str) -> PluginInfo[EnvironmentFactory]: ...
@overload
def get(kind: Literal["strategy"], name: str) -> PluginInfo[StrategyFactory]: ...
@overload
def get(kind: Literal["labeller"], name: str) -> PluginInfo[LabellerFactory]: ...
@overload
def get(kind: Literal["learner"], name: str) -> PluginInfo[LearnerFactory]: ...
@overload
def get(kind: Literal["model"], name: str) -> PluginInfo[ModelFamilyFactory]: ...
@overload
def get(kind: Literal["suite"], name: str) -> PluginInfo[Path]: ...
@overload
def get(kind: str, name: str) -> PluginInfo[Any]: ...
def get(kind: str, name: str) -> PluginInfo[Any]:
    """Look up one plugin (typed per kind, as :func:`factories`); unknown names raise
    :class:`UnknownNameError` with close matches."""
    plugins = registry()[kind]
    if name not in plugins:
        raise UnknownNameError(kind, name, plugins)
    return plugins[name]


class Factories(Mapping[str, F], Generic[F]):
    """``{name: factory}`` of one kind, read-only; a factory is imported when it is looked up, so
    listing the names imports no plugin's back-end."""

    def __init__(self, kind: str):
        self.kind = kind

    def __getitem__(self, name: str) -> F:
        factory: F = get(self.kind, name).factory
        return factory

    def __contains__(self, name: object) -> bool:
        return name in registry()[self.kind]

    def __iter__(self) -> Iterator[str]:
        return iter(registry()[self.kind])

    def __len__(self) -> int:
        return len(registry()[self.kind])

    def __repr__(self) -> str:
        return f"Factories({self.kind!r}: {', '.join(self)})"


@overload
def factories(kind: Literal["environment"]) -> Factories[EnvironmentFactory]: ...
@overload
def factories(kind: Literal["strategy"]) -> Factories[StrategyFactory]: ...
@overload
def factories(kind: Literal["labeller"]) -> Factories[LabellerFactory]: ...
@overload
def factories(kind: Literal["learner"]) -> Factories[LearnerFactory]: ...
@overload
def factories(kind: Literal["model"]) -> Factories[ModelFamilyFactory]: ...
@overload
def factories(kind: Literal["suite"]) -> Factories[Path]: ...
@overload
def factories(kind: str) -> Factories[Any]: ...
def factories(kind: str) -> Factories[Any]:
    """``{name: factory}`` for one kind (typed per kind: :data:`StrategyFactory` …; a suite's
    "factory" is its YAML file's path), each factory imported on first lookup."""
    return Factories(kind)


def environment(name: str) -> Environment:
    """A fresh instance of the environment ``name``, with ``name`` set from the registry."""
    env: Environment = factories("environment")[name]()
    env.name = name
    return env
