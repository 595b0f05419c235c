"""Plugin discovery: entry points only, distributions recorded, duplicates refused."""

from __future__ import annotations

import types

import pluggy
import pytest

import pbrl_bench
from pbrl_bench import UnknownNameError, hookspecs, registry
from pbrl_bench.api.errors import DuplicatePluginError


def manager(*plugins) -> pluggy.PluginManager:
    pm = pluggy.PluginManager(registry.PROJECT)
    pm.add_hookspecs(hookspecs)
    for plugin in plugins:
        pm.register(plugin)
    return pm


def strategy_plugin(module_name: str, names: list[str]) -> types.ModuleType:
    module = types.ModuleType(module_name)

    @pbrl_bench.hookimpl
    def pbrl_bench_strategies():
        return {name: pbrl_bench.strategies()["oprl-uniform"] for name in names}

    module.pbrl_bench_strategies = pbrl_bench_strategies
    return module


def test_duplicate_names_are_an_error_naming_both_plugins():
    pm = manager(strategy_plugin("dist_one", ["same"]), strategy_plugin("dist_two", ["same"]))
    with pytest.raises(DuplicatePluginError) as info:
        registry.build_registry(pm)
    message = str(info.value)
    assert "'same'" in message and "dist_one" in message and "dist_two" in message


def test_distinct_names_from_two_plugins_coexist():
    pm = manager(strategy_plugin("dist_one", ["a"]), strategy_plugin("dist_two", ["b"]))
    found = registry.build_registry(pm)["strategy"]
    assert set(found) == {"a", "b"}
    assert found["a"].distribution == "dist_one" and found["b"].distribution == "dist_two"


def test_first_party_plugins_load_through_entry_points():
    pm = registry.plugin_manager()
    names = {name for name, _ in pm.list_name_plugin()}
    first_party = {n.split("::")[1] for n in names if n.startswith("pbrl-bench==")}
    assert first_party == {"environments", "strategies", "labellers", "learners", "suites"}
    for kind in registry.KINDS:
        infos = registry.registry()[kind].values()
        assert infos and any(info.distribution == "pbrl-bench" for info in infos), kind


def test_unknown_names_suggest_close_matches():
    with pytest.raises(UnknownNameError) as info:
        registry.get("strategy", "oprl-unifrom")
    assert info.value.close[0] == "oprl-uniform"
    assert "did you mean: oprl-uniform" in str(info.value)
    assert isinstance(info.value, KeyError) and isinstance(info.value, pbrl_bench.PbrlBenchError)
