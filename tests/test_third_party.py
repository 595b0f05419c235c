"""A third party's plugin, installed as its own distribution, works end to end (through Ray);
a plugin that raises fails its own trial only."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench.api.references import REFERENCE_ROWS

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "diverse-pairs-strategy"
BROKEN = REPO / "tests" / "fixtures" / "broken_strategy"
ATTACK = REPO / "tests" / "fixtures" / "sealed_attack"
CLASHING = REPO / "tests" / "fixtures" / "clashing_entry_point"
MISSPELT = REPO / "tests" / "fixtures" / "misspelt_hook"
TOY_MODEL = REPO / "tests" / "fixtures" / "toy_model_family"
BROKEN_MESSAGE = "broken-strategy fixture: select() always fails"


def pip_install(source: Path, target: Path, scratch: Path) -> None:
    """``pip install --no-deps --no-build-isolation --target TARGET`` of a copy of ``source``
    (building in place would leave build/ and *.egg-info in the repository)."""
    copy = scratch / source.name
    shutil.copytree(source, copy, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--no-index", "--target", str(target), str(copy)],
        check=True, capture_output=True, text=True, timeout=300,
    )


def with_path(target: Path) -> dict[str, str]:
    path = os.pathsep.join(p for p in (str(target), os.environ.get("PYTHONPATH", "")) if p)
    return {"PYTHONPATH": path, "RAY_USAGE_STATS_ENABLED": "0"}


@pytest.fixture(scope="module")
def plugins(tmp_path_factory) -> Path:
    """A folder holding the example package and the broken fixture, as ``pip --target`` makes."""
    target = tmp_path_factory.mktemp("site")
    scratch = tmp_path_factory.mktemp("build")
    for source in (EXAMPLE, BROKEN, ATTACK):
        pip_install(source, target, scratch)
    return target


def listing(run_cli, env: dict[str, str], cwd: Path) -> list[dict]:
    result = run_cli("list", "--json", env=env, cwd=cwd)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_installed_plugins_are_listed_with_their_distribution(plugins, run_cli, tmp_path):
    rows = {(row["kind"], row["name"]): row for row in listing(run_cli, with_path(plugins), tmp_path)}
    example = rows["strategy", "example/diverse-pairs"]
    assert example["distribution"] == "pbrl-bench-example-strategy"
    assert example["version"] == "0.1.0" and example["online"] is False
    assert rows["strategy", "fixture/broken"]["distribution"] == "pbrl-bench-broken-strategy"
    assert rows["strategy", "sim-oprl"]["distribution"] == "pbrl-bench"  # first party still there


@pytest.fixture(scope="module")
def mixed_run(plugins, run_cli_module, tmp_path_factory):
    """One sealed smoke run on Star MDP of the example strategy, a first-party one and the two
    failing fixtures (one raises, one reaches for its environment): ``(result, folder)``."""
    cwd = tmp_path_factory.mktemp("mixed")
    out = cwd / "run"
    result = run_cli_module("run", "--suite", "smoke", "--env", "star-mdp",
                            "--strategy", "example/diverse-pairs", "--strategy", "oprl-uniform",
                            "--strategy", "fixture/broken", "--strategy", "fixture/peek-environment",
                            "--seeds", "1", "--budget", "8", "--output", out,
                            env=with_path(plugins), cwd=cwd)
    return result, out


FAILING = {"fixture/broken", "fixture/peek-environment"}


def test_the_example_strategy_runs_in_a_suite(mixed_run):
    result, out = mixed_run
    assert result.returncode == 1, result.stderr[-3000:]  # completed, with the fixtures' trials failed
    curves = pd.read_csv(out / "curves.csv")
    mine = curves[curves["strategy"] == "example/diverse-pairs"]
    assert mine["n_prefs"].tolist() == [0, 4, 8]
    assert mine["score"].notna().all() and (~mine["online"]).all()
    assert set(curves["strategy"]) == {"example/diverse-pairs", "oprl-uniform", *REFERENCE_ROWS}
    assert "example/diverse-pairs" in (out / "leaderboard.md").read_text()


def test_a_raising_plugin_fails_only_its_own_trial(mixed_run):
    result, out = mixed_run
    assert result.returncode == 1, result.stderr[-3000:]
    trials = pd.read_csv(out / "trials.csv").fillna("")
    broken = trials[trials["strategy"] == "fixture/broken"]
    assert len(broken) == 1 and broken["status"].item() == "failed"
    assert BROKEN_MESSAGE in broken["error"].item()
    others = trials[~trials["strategy"].isin(FAILING)]
    assert len(others) == 3 and set(others["status"]) == {"finished"}  # two strategies + references
    curves = pd.read_csv(out / "curves.csv")
    assert curves.loc[curves["strategy"] == "oprl-uniform", "n_prefs"].tolist() == [0, 4, 8]
    assert not FAILING & set(curves["strategy"])
    assert BROKEN_MESSAGE in result.stderr


def test_a_sealed_strategy_reaching_for_an_environment_fails_only_its_own_trial(mixed_run):
    result, out = mixed_run
    assert result.returncode == 1, result.stderr[-3000:]
    trials = pd.read_csv(out / "trials.csv").fillna("").set_index("strategy")
    attack = trials.loc["fixture/peek-environment"]
    assert attack["status"] == "failed"
    assert ("IntegrityError: sealed strategy 'fixture/peek-environment' failed integrity: reading the file of "
            "environment module pbrl_bench_plugins.environments.star_mdp") in attack["error"]
    assert set(trials.drop(sorted(FAILING))["status"]) == {"finished"}
    assert trials["sealed"].astype(bool).all()
    curves = pd.read_csv(out / "curves.csv")
    assert curves.loc[curves["strategy"] == "example/diverse-pairs", "n_prefs"].tolist() == [0, 4, 8]
    assert curves["sealed"].all()


def test_a_plugin_reusing_a_first_party_entry_point_name(run_cli, tmp_path):
    target = tmp_path / "site"
    pip_install(CLASHING, target, tmp_path)
    names = {row["name"] for row in listing(run_cli, with_path(target), tmp_path)}
    assert "fixture/clash" in names
    assert {"sim-oprl", "oprl-uniform", "pbop"} <= names


def test_a_misspelt_hook_is_exit_2_naming_the_module_and_the_hook(run_cli, tmp_path):
    target = tmp_path / "site"
    pip_install(MISSPELT, target, tmp_path)
    result = run_cli("list", env=with_path(target), cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert "pbrl_bench_misspelt_hook" in lines[0] and "'pbrl_bench_strategy'" in lines[0]
    assert "did you mean pbrl_bench_strategies" in lines[0]


TOY_TRIAL = """
import json, sys
import pbrl_bench
import pbrl_bench_toy_model_family as toy
assert "toy/counts" in pbrl_bench.model_families()
curve = pbrl_bench.run_trial({"env": "gridworld", "strategy": "sim-oprl", "budget": 8, "seed": 0,
                              "transition_model": "toy/counts"})
print(json.dumps({"fits": toy.CountFamily.fits, "n_prefs": curve["n_prefs"].tolist(),
                  "score": curve["score"].tolist()}))
"""


def test_a_third_party_model_family_runs_a_trial_with_no_core_edit(tmp_path):
    target = tmp_path / "site"
    pip_install(TOY_MODEL, target, tmp_path)
    result = subprocess.run([sys.executable, "-c", TOY_TRIAL], capture_output=True, text=True, timeout=300,
                            env={**os.environ, **with_path(target)}, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["fits"] == 1 and out["n_prefs"] == [0, 4, 8]
    assert all(-50 < score <= 100.0 + 1e-9 for score in out["score"])

