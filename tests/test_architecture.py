"""The layout's rules: plugins import only public names, the API package is light, learned
models declare capabilities, model families are chosen by name and checked against the spaces,
and the contract checks come one per rule."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import EnumerableModel, FactoredModel, LearnedModel, Objective, PbrlBenchError, SteppableModel
from pbrl_bench.testing import Check, labeller_checks, parametrize_with_checks, strategy_checks

REPO = Path(__file__).resolve().parents[1]
PUBLIC_MODULES = {"pbrl_bench", "pbrl_bench.testing"}


def imports(path: Path) -> list[tuple[str, list[str], int]]:
    """(module, names, line) of every import in a file."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.append((node.module, [alias.name for alias in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            found += [(alias.name, [], node.lineno) for alias in node.names]
    return found


@pytest.mark.parametrize("root", ["plugins", "examples"])
def test_plugins_import_only_public_names(root):
    offences = []
    for path in sorted((REPO / root).rglob("*.py")):
        for module, names, line in imports(path):
            if module.split(".")[0] != "pbrl_bench":
                continue
            where = f"{path.relative_to(REPO)}:{line}"
            if module not in PUBLIC_MODULES:
                offences.append(f"{where} imports private module {module}")
            elif module == "pbrl_bench":
                offences += [f"{where} imports {n}, not in pbrl_bench.__all__" for n in names
                             if n not in pbrl_bench.__all__]
    assert not offences, "\n".join(offences)


def test_every_public_name_resolves():
    for name in pbrl_bench.__all__:
        assert getattr(pbrl_bench, name) is not None, name


def test_the_api_package_imports_no_heavy_back_end():
    code = ("import json, sys, pbrl_bench.api.strategy, pbrl_bench.api.model, pbrl_bench.api.learner; "
            "print(json.dumps(sorted(m for m in ('torch', 'ray', 'stable_baselines3', 'pbrl_bench_plugins') "
            "if m in sys.modules)))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(result.stdout) == []


LAYERS = (("version",), ("api",), ("mdp",), ("models",), ("experiment",), ("sealed", "report"), ("trial",),
          ("run",), ("testing", "__init__", "__main__"))
"""The core's layers, bottom first (docs/architecture.md, "Dependencies between layers"): a module
imports, at the top or inside a function, only modules of its own layer or of a layer below."""


def core_imports() -> dict[str, set[str]]:
    """{module: the core modules it imports} for every module of ``pbrl_bench``; ``from package
    import name`` counts as importing the submodule ``package.name`` where there is one."""
    found: dict[str, set[str]] = {}
    for path in sorted((REPO / "pbrl_bench").rglob("*.py")):
        parts = path.relative_to(REPO).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        targets = set()
        for imported, names, _ in imports(path):
            if imported.split(".")[0] != "pbrl_bench":
                continue
            submodules = {f"{imported}.{n}" for n in names
                          if (REPO / Path(*f"{imported}.{n}".split("."))).with_suffix(".py").exists()}
            targets |= submodules or {imported}
        found[module] = targets - {module}
    return found


def layer(module: str) -> int:
    return next(i for i, names in enumerate(LAYERS) if package(module) in names)


def test_no_core_import_runs_up_a_layer():
    upward = {(m, t) for m, targets in core_imports().items() for t in targets if layer(t) > layer(m)}
    assert not upward, "\n".join(f"{m} imports {t}" for m, t in sorted(upward))


def reaches(graph: dict[str, set[str]], start: str, goal: str) -> bool:
    """Whether ``goal`` can be reached from ``start`` along ``graph``'s edges."""
    seen, todo = set(), [start]
    while todo:
        for nxt in graph.get(todo.pop(), ()):
            if nxt == goal:
                return True
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return False


def package(module: str) -> str:
    return module.split(".")[1] if "." in module else "__init__"


def test_no_two_core_packages_import_each_other():
    edges = {(package(m), package(t)) for m, targets in core_imports().items() for t in targets
             if package(m) != package(t)}
    graph: dict[str, set[str]] = {}
    for start, end in edges:
        graph.setdefault(start, set()).add(end)

    cycles = [f"{a} <-> {b}" for a, b in sorted(edges) if reaches(graph, b, a)]
    assert not cycles, "\n".join(cycles)


def test_no_core_modules_import_each_other_in_a_circle():
    graph = core_imports()
    circles = sorted(f"{m} -> {t}" for m, targets in graph.items() for t in targets if reaches(graph, t, m))
    assert not circles, "\n".join(circles)


def fitted(env_name: str):
    from pbrl_bench.experiment.datasets import load_offline
    from pbrl_bench.experiment.families import model_spec

    env = pbrl_bench.environments()[env_name]
    family = pbrl_bench.model_families()[env.defaults.transition_model](steps=20)
    return family.fit(load_offline(env, "paper", 0), model_spec(env), seed=0)


def test_tabular_models_are_enumerable_and_u_t_has_one_signature():
    model = fitted("star-mdp")
    assert isinstance(model, EnumerableModel) and isinstance(model, LearnedModel)
    assert not isinstance(model, SteppableModel) and not isinstance(model, FactoredModel)
    S, A = model.n_states, model.n_actions
    table = model.u_T(np.arange(S)[:, None], np.arange(A)[None])
    assert table.shape == (S, A)
    assert model.u_T([1, 2], [0, 3]).tolist() == [table[1, 0], table[2, 3]]


def test_learners_refuse_a_model_they_do_not_support_in_one_line():
    model = fitted("star-mdp")
    learner = pbrl_bench.learners()["factored-dp"]()
    with pytest.raises(PbrlBenchError) as info:
        learner.optimize(model, Objective(table=np.zeros((model.n_states, model.n_actions))))
    message = str(info.value)
    assert "accepts FactoredModel" in message and "EnumerableModel" in message and "\n" not in message


def test_a_model_family_is_chosen_by_name_and_checked_against_the_spaces():
    base = {"env": "gridworld", "strategy": "oprl-uniform", "budget": 4, "seed": 0}
    with pytest.raises(PbrlBenchError) as info:
        pbrl_bench.run_trial({**base, "transition_model": "factored"})
    message = str(info.value)
    assert "transition_model 'factored' supports MultiDiscrete observations, not Discrete" in message
    assert "models for it: counts, linear, mlp" in message
    with pytest.raises(PbrlBenchError, match="unknown model 'mpl' .did you mean: mlp"):
        pbrl_bench.run_trial({**base, "transition_model": "mpl"})
    counts = pbrl_bench.run_trial({**base, "transition_model": "counts", "budget": 4})
    assert counts["n_prefs"].tolist() == [0, 4]


def test_contract_checks_come_one_per_rule():
    checks = list(strategy_checks(pbrl_bench.strategies()["oprl-uniform"], budget=4, batch_size=2))
    assert all(isinstance(c, Check) for c in checks)
    assert [c.rule for c in checks] == ["online-flag", "select-contract", "trial-runs", "curve", "budget",
                                        "reproducible", "sealable", "constructor"]
    mark = parametrize_with_checks(labeller_checks(pbrl_bench.labellers()["deterministic"]))
    assert mark.args[0] == "check" and [c.rule for c in mark.args[1]] == ["outcomes", "deterministic",
                                                                          "prefers-higher", "constructor"]
    assert mark.kwargs["ids"][0].endswith("::outcomes")


@parametrize_with_checks(labeller_checks(pbrl_bench.labellers()["bradley-terry"]))
def test_bradley_terry_rule(check):
    check()


@pytest.mark.parametrize("old", sorted(pbrl_bench.RENAMED))
def test_a_renamed_public_name_still_resolves_for_one_release_with_a_warning(old):
    with pytest.warns(DeprecationWarning, match=f"pbrl_bench.{old} is now pbrl_bench.{pbrl_bench.RENAMED[old]}"):
        value = getattr(pbrl_bench, old)
    assert value is getattr(pbrl_bench, pbrl_bench.RENAMED[old]) and old not in pbrl_bench.__all__


def test_every_package_of_the_tree_is_installed():
    """A non-editable install (tox, CI) ships only the packages pyproject.toml lists: every folder
    with an ``__init__.py`` under ``pbrl_bench/`` and ``plugins/`` must be among them."""
    import tomllib

    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    roots = {folder: name for name, folder in config["package-dir"].items()}
    found = {".".join([roots[init.relative_to(REPO).parts[0]], *init.relative_to(REPO).parts[1:-1]])
             for root in roots for init in (REPO / root).rglob("__init__.py") if "fixtures" not in init.parts}
    assert found - set(config["packages"]) == set()
