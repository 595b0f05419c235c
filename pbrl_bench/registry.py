"""Plugin discovery through pluggy and the ``pbrl_bench`` entry-point group."""

from __future__ import annotations

import functools
import importlib.metadata
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import pluggy

from pbrl_bench import hookspecs
from pbrl_bench.errors import DuplicatePluginError, UnknownNameError

PROJECT = "pbrl_bench"
KINDS = ("environment", "strategy", "labeller", "learner", "suite")
_HOOKS = {
    "environment": "pbrl_bench_environments",
    "strategy": "pbrl_bench_strategies",
    "labeller": "pbrl_bench_labellers",
    "learner": "pbrl_bench_learners",
    "suite": "pbrl_bench_suites",
}

hookimpl = pluggy.HookimplMarker(PROJECT)


@dataclass(frozen=True)
class PluginInfo:
    """One registered plugin: its kind, name, factory and where it came from."""

    kind: str
    name: str
    factory: Any
    distribution: str
    version: str


def _distribution_of(pm: pluggy.PluginManager, plugin: object) -> tuple[str, str]:
    name = pm.get_name(plugin) or ""
    if "::" in name:
        dist, version = name.split("::")[0].rsplit("==", 1)
        return dist, version
    return getattr(plugin, "__name__", repr(plugin)), "unknown"


def build_registry(pm: pluggy.PluginManager) -> dict[str, dict[str, PluginInfo]]:
    """Call every hook of ``pm`` and index the results by kind and name.

    Raises :class:`DuplicatePluginError` naming both distributions when two
    plugins register the same name for one kind.
    """
    registry: dict[str, dict[str, PluginInfo]] = {kind: {} for kind in KINDS}
    for kind, hook_name in _HOOKS.items():
        hook = getattr(pm.hook, hook_name)
        for impl in hook.get_hookimpls():
            provided: Mapping[str, Any] = impl.function() or {}
            dist, version = _distribution_of(pm, impl.plugin)
            for name, factory in provided.items():
                if name in registry[kind]:
                    other = registry[kind][name]
                    raise DuplicatePluginError(
                        f"{kind} {name!r} is registered by both {other.distribution!r} "
                        f"and {dist!r}; uninstall one of them"
                    )
                registry[kind][name] = PluginInfo(kind, name, factory, dist, version)
    return registry


def plugin_manager() -> pluggy.PluginManager:
    """A fresh manager with every installed ``pbrl_bench`` entry point loaded.

    Each entry point is registered as ``DIST==VERSION::ENTRY_POINT``, so two
    distributions may both name an entry point ``strategies`` (pluggy's own
    ``load_setuptools_entrypoints`` would keep only one of them).
    """
    pm = pluggy.PluginManager(PROJECT)
    pm.add_hookspecs(hookspecs)
    seen = set()
    for dist in importlib.metadata.distributions():
        for ep in dist.entry_points:
            key = (dist.metadata["name"], ep.name)
            if ep.group != PROJECT or key in seen:
                continue
            seen.add(key)
            pm.register(ep.load(), name=f"{dist.metadata['name']}=={dist.version}::{ep.name}")
    return pm


@functools.cache
def registry() -> dict[str, dict[str, PluginInfo]]:
    """The process-wide registry (built once, on first use)."""
    return build_registry(plugin_manager())


def get(kind: str, name: str) -> PluginInfo:
    """Look up one plugin; unknown names raise :class:`UnknownNameError` with close matches."""
    plugins = registry()[kind]
    if name not in plugins:
        raise UnknownNameError(kind, name, plugins)
    return plugins[name]


def factories(kind: str) -> dict[str, Callable]:
    """``{name: factory}`` for one kind."""
    return {name: info.factory for name, info in registry()[kind].items()}
