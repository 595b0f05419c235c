"""Plugin names with '/', spaces, dots and unicode work in every command and every file name."""

from __future__ import annotations

import json
import re
import types

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_registry import manager
from test_third_party import REPO, pip_install, with_path

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.api import registry
from pbrl_bench.experiment.config import TrialConfig, file_name
from pbrl_bench.experiment.datasets import dataset_id

ODD = REPO / "tests" / "fixtures" / "odd_names"
ENV = "holdout/river-chain"
NAMES = {"environment": ENV, "model": "holdout counts v1.0", "labeller": "holdout/déterministe",
         "learner": "holdout.dp", "strategy": "holdout/uniform pairs ü", "suite": "holdout/river suite"}
SAFE = re.compile(r"[A-Za-z0-9_-]+")


@settings(max_examples=200, deadline=None)
@given(st.text(min_size=1, max_size=30), st.text(min_size=1, max_size=30))
def test_file_names_are_safe_and_distinct(a, b):
    assert SAFE.fullmatch(file_name(a))
    if a != b:
        assert file_name(a) != file_name(b)
    if SAFE.fullmatch(a):
        assert file_name(a) == a


def test_first_party_names_keep_their_file_names_and_odd_ones_are_mapped():
    assert file_name("star-mdp") == "star-mdp" and file_name("sim_oprl") == "sim_oprl"
    assert file_name(ENV).startswith("holdout-river-chain-")
    trial = TrialConfig(env=ENV, strategy="a b/ü", budget=4, dataset="mix-0.5")
    assert "/" not in trial.trial_id and SAFE.fullmatch(trial.trial_id)
    ns, _, name = dataset_id(ENV, "mix-0.5", 0).partition("/")
    assert ns == "pbrl-bench" and SAFE.fullmatch(name)


@pytest.mark.parametrize("name", ["", " padded", "line\nbreak", "tab\there", 3, None])
def test_a_name_no_file_can_hold_is_refused_at_registration(name):
    module = types.ModuleType("odd_plugin")

    @pbrl_bench.hookimpl
    def pbrl_bench_strategies():
        return {name: "pbrl_bench_plugins.strategies.oprl:OPRLUniform"}

    module.pbrl_bench_strategies = pbrl_bench_strategies
    with pytest.raises(PbrlBenchError) as info:
        registry.build_registry(*manager(module))
    message = str(info.value)
    assert "\n" not in message and "odd_plugin" in message and repr(name) in message


@pytest.fixture(scope="module")
def odd_site(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    pip_install(ODD, target, tmp_path_factory.mktemp("build"))
    return target


@pytest.mark.slow
def test_odd_names_work_in_every_command(odd_site, run_cli, tmp_path):
    env = with_path(odd_site)
    listed = json.loads(run_cli("list", "--json", env=env, cwd=tmp_path).stdout)
    assert {(r["kind"], r["name"]) for r in listed} >= set(NAMES.items())
    built = run_cli("datasets", "build", ENV, "mix-0.5", env=env, cwd=tmp_path)
    assert built.returncode == 0, built.stderr[-2000:]
    run = run_cli("run", "--suite", NAMES["suite"], "--env", ENV, "--strategy", NAMES["strategy"],
                  "--strategy", "oprl-uniform", "--labeller", NAMES["labeller"], "--workers", "2",
                  "--unsealed",  # the fixture keeps every plugin in one module, its environment's
                  env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    (out,) = (tmp_path / "runs").iterdir()  # the default folder, named from the suite
    assert out.name == file_name(NAMES["suite"])
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 6 and set(trials["status"]) == {"finished"}
    assert set(trials["env"]) == {ENV} and set(trials["dataset"]) == {"paper", "mix-0.5"}
    curves = pd.read_csv(out / "curves.csv")
    assert set(curves["strategy"]) >= {NAMES["strategy"], "oprl-uniform"}
    assert set(curves["labeller"]) == {NAMES["labeller"]}
    for path in (out / "tune").iterdir():
        assert "/" not in path.name and " " not in path.name
    board = run_cli("leaderboard", out, "--out", tmp_path / "board" / "river", env=env, cwd=tmp_path)
    assert board.returncode == 0, board.stderr[-2000:]
    assert NAMES["strategy"] in (tmp_path / "board" / "river.md").read_text()
    plots = {path.name for path in (tmp_path / "board").glob("river-*.png")}
    assert "river-profiles.png" in plots and len(plots) == 3, plots  # a curve plot per dataset, the profiles
