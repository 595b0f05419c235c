"""Plugin discovery: entry points only, origins recorded, duplicates and misspelt hooks refused,
factories imported lazily."""

from __future__ import annotations

import json
import subprocess
import sys
import types

import pluggy
import pytest

import pbrl_bench
from pbrl_bench import DuplicatePluginError, PbrlBenchError, UnknownNameError
from pbrl_bench.api import hooks, registry


def manager(*plugins: types.ModuleType) -> tuple[pluggy.PluginManager, dict[int, registry.Origin]]:
    pm = pluggy.PluginManager(hooks.PROJECT)
    pm.add_hookspecs(hooks)
    origins = {}
    for plugin in plugins:
        pm.register(plugin)
        origins[id(plugin)] = registry.Origin(f"{plugin.__name__}-dist", "1.0", plugin.__name__)
    return pm, origins


def strategy_plugin(module_name: str, names: list[str]) -> types.ModuleType:
    module = types.ModuleType(module_name)

    @pbrl_bench.hookimpl
    def pbrl_bench_strategies():
        return {name: "pbrl_bench_plugins.strategies.oprl:OPRLUniform" for name in names}

    module.pbrl_bench_strategies = pbrl_bench_strategies
    return module


def test_duplicate_names_are_an_error_naming_both_distributions():
    with pytest.raises(DuplicatePluginError) as info:
        registry.build_registry(*manager(strategy_plugin("one", ["same"]), strategy_plugin("two", ["same"])))
    message = str(info.value)
    assert "'same'" in message and "one-dist" in message and "two-dist" in message


@pytest.mark.parametrize("name", ["references", "random", "pi-star-offline"])
def test_a_strategy_may_not_take_a_reference_row_s_name(name):
    with pytest.raises(PbrlBenchError) as info:
        registry.build_registry(*manager(strategy_plugin("mine", [name])))
    message = str(info.value)
    assert f"strategy name {name!r} is reserved" in message and "zero-reward" in message and "\n" not in message


def test_distinct_names_from_two_plugins_coexist_with_their_origins():
    found = registry.build_registry(*manager(strategy_plugin("one", ["a"]), strategy_plugin("two", ["b"])))
    assert set(found["strategy"]) == {"a", "b"}
    assert found["strategy"]["a"].distribution == "one-dist" and found["strategy"]["b"].version == "1.0"
    assert found["strategy"]["a"].factory is pbrl_bench.strategies()["oprl-uniform"]


def test_a_misspelt_hook_is_an_error_naming_its_module_and_the_hook():
    module = types.ModuleType("typo_plugin")

    @pbrl_bench.hookimpl
    def pbrl_bench_strategy():
        return {}

    module.pbrl_bench_strategy = pbrl_bench_strategy
    with pytest.raises(PbrlBenchError) as info:
        registry.build_registry(*manager(module))
    message = str(info.value)
    assert "typo_plugin" in message and "'pbrl_bench_strategy'" in message
    assert "did you mean pbrl_bench_strategies" in message and "\n" not in message


def test_a_hook_returning_no_mapping_is_an_error():
    module = types.ModuleType("listy")

    @pbrl_bench.hookimpl
    def pbrl_bench_strategies():
        return ["oprl-uniform"]

    module.pbrl_bench_strategies = pbrl_bench_strategies
    with pytest.raises(PbrlBenchError, match="listy: pbrl_bench_strategies.. must return a mapping"):
        registry.build_registry(*manager(module))


def test_a_lazy_factory_that_does_not_import_is_one_line():
    module = types.ModuleType("ghost")

    @pbrl_bench.hookimpl
    def pbrl_bench_strategies():
        return {"ghost/missing": "no_such_module_anywhere:Thing"}

    module.pbrl_bench_strategies = pbrl_bench_strategies
    info = registry.build_registry(*manager(module))["strategy"]["ghost/missing"]
    with pytest.raises(PbrlBenchError, match="strategy 'ghost/missing' of ghost-dist: cannot load"):
        _ = info.factory


def test_first_party_plugins_load_through_entry_points():
    pm, origins = registry.plugin_manager()
    names = {name for name, _ in pm.list_name_plugin()}
    first_party = {n.split("/", 1)[1] for n in names if n.startswith("pbrl-bench/")}
    assert first_party == {"environments", "strategies", "labellers", "learners", "models", "suites"}
    for kind in registry.KINDS:
        infos = registry.registry()[kind].values()
        assert infos and any(info.distribution == "pbrl-bench" for info in infos), kind


def test_unknown_names_suggest_close_matches():
    with pytest.raises(UnknownNameError) as info:
        registry.get("strategy", "oprl-unifrom")
    assert info.value.close[0] == "oprl-uniform"
    assert "did you mean: oprl-uniform" in str(info.value)
    assert isinstance(info.value, KeyError) and isinstance(info.value, pbrl_bench.PbrlBenchError)


LISTING = """
import contextlib, io, json, sys
import pbrl_bench
from pbrl_bench.run.cli import main
dict(pbrl_bench.strategies()), dict(pbrl_bench.labellers()), dict(pbrl_bench.suites())
list(pbrl_bench.learners()), list(pbrl_bench.model_families())
with contextlib.redirect_stdout(io.StringIO()):
    assert main(["list"]) == 0 and main(["list", "--json"]) == 0
print(json.dumps(sorted(m for m in ("stable_baselines3", "torch", "ray", "minigrid") if m in sys.modules)))
"""


def test_listing_plugins_imports_no_torch_and_no_learner_back_end():
    """Listing (``pbrl-bench list`` with its suites' trial counts, and the package's listings)
    imports neither torch nor a learner's back-end: a factory is imported when it is looked up."""
    result = subprocess.run([sys.executable, "-c", LISTING], capture_output=True, text=True, timeout=120,
                            check=True)
    assert json.loads(result.stdout) == []


def test_a_listing_imports_a_factory_only_when_it_is_looked_up():
    learners = pbrl_bench.learners()
    assert "tabular-dp" in learners and "tabular-dq" not in learners and len(learners) == len(list(learners))
    assert learners["tabular-dp"] is registry.get("learner", "tabular-dp").factory
    with pytest.raises(UnknownNameError, match="did you mean: tabular-dp"):
        learners["tabular-dq"]
    assert learners.get("tabular-dq") is None


def test_environments_get_their_registered_name():
    envs = pbrl_bench.environments()
    assert all(env.name == name for name, env in envs.items())
