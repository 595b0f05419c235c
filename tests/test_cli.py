"""Bad input gets a clear one-line error (exit 2) naming the bad field and close matches."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench import PbrlBenchError, SuiteError
from pbrl_bench.experiment.suite import load_suite
from pbrl_bench.run import cli

FIRST_PARTY = {  # at least these (more may be added)
    "environment": {"star-mdp", "gridworld"},
    "strategy": {
        "oprl-uniform", "oprl-uncertainty", "sim-oprl", "sim-oprl/no-output-pessimism",
        "sim-oprl/no-rollout-pessimism", "sim-oprl/no-optimism", "pbop",
    },
    "labeller": {"bradley-terry", "deterministic"},
    "learner": {"tabular-dp"},
    "suite": {"smoke", "paper-tabular"},
}


def fails_with_one_line(capsys, argv: list[str]) -> str:
    """Run the CLI in-process; it must exit 2 with exactly one line on stderr."""
    try:
        status = cli.main(argv)
    except SystemExit as exc:  # argparse usage errors
        status = exc.code
    captured = capsys.readouterr()
    assert status == 2, (status, captured.err)
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("pbrl-bench: error: ")
    return lines[0]


@pytest.mark.parametrize(
    "argv, bad, close",
    [
        (["run", "--suite", "smoke", "--env", "star"], "'star'", "star-mdp"),
        (["run", "--suite", "smoke", "--env", "gridwrld"], "'gridwrld'", "gridworld"),
        (["run", "--suite", "smoke", "--strategy", "sim-opr"], "'sim-opr'", "sim-oprl"),
        (["run", "--suite", "smok"], "'smok'", "smoke"),
        (["run", "--suite", "paper-tabula"], "'paper-tabula'", "paper-tabular"),
        (["datasets", "build", "star"], "'star'", "star-mdp"),
    ],
)
def test_unknown_names(capsys, argv, bad, close):
    line = fails_with_one_line(capsys, argv)
    assert "unknown" in line and bad in line
    assert f"did you mean: {close}" in line


@pytest.mark.parametrize("value", ["0", "-3", "2.5", "abc", ""])
def test_bad_budget(capsys, value):
    line = fails_with_one_line(capsys, ["run", "--suite", "smoke", f"--budget={value}"])
    assert "--budget" in line and "positive integer" in line
    assert value in line


@pytest.mark.parametrize("value, says", [
    ("oracle_cut", "--reading must be NAME=VALUE"),
    ("oracle_cut=none", "reading 'oracle_cut' must be one of true-end, feasible, got 'none'"),
    ("cut=feasible", "unknown reading 'cut' for the environments of this run (star-mdp); readings: horizon, "
                     "oracle_cut, reward, selection"),
    ("reward=entered", "reading 'reward' of environment 'star-mdp' must be one of state-entered, decision-state"),
])
def test_bad_readings(capsys, tmp_path, value, says):
    line = fails_with_one_line(capsys, ["run", "--suite", "smoke", "--env", "star-mdp", "--reading", value,
                                        "--output", str(tmp_path / "run")])
    assert says in line
    assert not (tmp_path / "run").exists()


def test_a_reading_reaches_every_trial_of_the_plan():
    from pbrl_bench.experiment import suite

    trials = suite.expand(suite.get_suite("smoke"), envs=["star-mdp"], readings={"oracle_cut": "feasible"})
    assert trials and all(t.readings == {"oracle_cut": "feasible"} for t in trials)
    plain = suite.expand(suite.get_suite("smoke"), envs=["star-mdp"])
    assert {t.trial_id for t in trials}.isdisjoint(t.trial_id for t in plain)  # a reading is another trial
    both = suite.expand(suite.get_suite("paper-tabular"), readings={"reward": "decision-state"})
    assert {t.env: t.readings for t in both} == {"star-mdp": {"reward": "decision-state"}, "gridworld": {}}


def test_a_dataset_keeps_its_experiments_and_a_bad_one_is_one_line(capsys, tmp_path):
    from pbrl_bench.experiment import suite

    chosen = suite.get_suite("paper-halfcheetah")
    whole = suite.expand(chosen, seeds=6, check=False)
    kept = suite.expand(chosen, seeds=6, check=False, datasets=["medium-expert"])
    assert kept == [t for t in whole if t.dataset == "medium-expert"]  # the same trials, ids and order
    assert {t.seed for t in kept} == set(range(6)) and len(kept) < len(whole)
    assert len(suite.expand(suite.get_suite("paper-tabular"), datasets=["paper"])) == len(
        suite.expand(suite.get_suite("paper-tabular")))  # an experiment naming no dataset has "paper"
    line = fails_with_one_line(capsys, ["run", "--suite", "paper-halfcheetah", "--dataset", "expert",
                                        "--output", str(tmp_path / "run")])
    assert "unknown dataset in suite 'paper-halfcheetah' 'expert'" in line
    assert "known: medium, medium-expert, random" in line
    line = fails_with_one_line(capsys, ["run", "--suite", "paper", "--env", "sepsis", "--dataset", "random",
                                        "--output", str(tmp_path / "run")])
    assert "on sepsis" in line and "known: paper" in line
    assert not (tmp_path / "run").exists()


def test_a_termination_reaches_every_trial_and_a_bad_one_is_one_line(capsys, tmp_path):
    from pbrl_bench.experiment import suite

    sensitivity = suite.expand(suite.get_suite("sensitivity"), envs=["sepsis"], settings={"termination": "end"})
    assert {t.termination for t in sensitivity} == {"end"}  # over the suite's own termination: absorb
    with pytest.raises(PbrlBenchError, match="override the settings termination, learner, not 'lambda_T'"):
        suite.expand(suite.get_suite("smoke"), settings={"lambda_T": "1"})
    line = fails_with_one_line(capsys, ["run", "--suite", "smoke", "--termination", "absorbing",
                                        "--output", str(tmp_path / "run")])
    assert "--termination" in line and "'end', 'absorb'" in line
    line = fails_with_one_line(capsys, ["run", "--suite", "smoke", "--learner", "sb3-ppp",
                                        "--output", str(tmp_path / "run")])
    assert "sb3-ppp" in line and "sb3-ppo" in line  # an unknown learner names the installed ones
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("flag", ["--seeds", "--workers"])
def test_bad_seeds_and_workers(capsys, flag):
    line = fails_with_one_line(capsys, ["run", "--suite", "smoke", f"{flag}=0"])
    assert flag in line and "positive integer" in line


def test_unknown_subcommand_and_missing_suite(capsys):
    assert "invalid choice" in fails_with_one_line(capsys, ["bogus"])
    assert "--suite" in fails_with_one_line(capsys, ["run"])


def test_leaderboard_of_a_folder_without_results(capsys, tmp_path):
    line = fails_with_one_line(capsys, ["leaderboard", str(tmp_path)])
    assert str(tmp_path) in line and "curves.csv" in line


def test_a_real_process_prints_one_line(run_cli):
    """The same, in a real process: nothing else (warnings, tracebacks) leaks to stderr."""
    result = run_cli("run", "--suite", "smoke", "--strategy", "oprl-unifrom", "--budget", "4")
    assert result.returncode == 2
    assert result.stderr.splitlines() == [result.stderr.strip()]
    assert "did you mean: oprl-uniform" in result.stderr
    result = run_cli("run", "--suite", "smoke", "--budget", "-3")
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1
    assert "--budget" in result.stderr


# ------------------------------------------------------------------ suite files

GOOD = """\
name: mine
seeds: 1
strategies: [oprl-uniform]
experiments:
  - env: star-mdp
    budget: 4
"""


@pytest.mark.parametrize(
    "text, field",
    [
        (GOOD.replace("seeds: 1", "seedz: 1"), "seedz"),
        (GOOD.replace("    budget: 4", "    budget: 4\n    budgett: 3"), "budgett"),
        (GOOD.replace("  - env: star-mdp\n    budget: 4", "  - budget: 4"), "env"),
        (GOOD.replace("budget: 4", "budget: 0"), "budget"),
        (GOOD.replace("budget: 4", "budget: many"), "budget"),
        (GOOD.replace("seeds: 1", "seeds: -1"), "seeds"),
        (GOOD.replace("name: mine\n", ""), "name"),
        (GOOD.replace("strategies: [oprl-uniform]", "strategies: oprl-uniform"), "strategies"),
        (GOOD.replace("experiments:\n", "experiments: 3\n").split("  - env")[0], "experiments"),
        (GOOD.replace("strategies: [oprl-uniform]", "strategies: [oprl-uniform"), "line"),
        ("- just\n- a list\n", "top level"),
        (GOOD.replace("  - env: star-mdp\n    budget: 4", "  - null"), "experiments[0]"),  # found by test_fuzz
    ],
)
def test_malformed_suite_names_the_file_and_the_field(tmp_path: Path, text, field):
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    with pytest.raises(SuiteError) as info:
        load_suite(path)
    message = str(info.value)
    assert str(path) in message and field in message
    assert "\n" not in message


def test_a_good_suite_loads(tmp_path: Path):
    path = tmp_path / "mine.yaml"
    path.write_text(GOOD)
    suite = load_suite(path)
    assert suite.name == "mine" and suite.seeds == 1
    assert suite.experiments[0]["env"] == "star-mdp" and suite.experiments[0]["budget"] == 4


# ------------------------------------------------------------------------ list


def test_list_json_names_every_first_party_plugin(capsys):
    from pbrl_bench.experiment.suite import expand, get_suite

    assert cli.main(["list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    for row in rows:
        assert {"kind", "name", "distribution", "version"} <= set(row)
        assert ("online" in row) == (row["kind"] == "strategy")
    mine = [row for row in rows if row["distribution"] == "pbrl-bench"]
    for kind, names in FIRST_PARTY.items():
        assert names <= {row["name"] for row in mine if row["kind"] == kind}, kind
    assert all(row["version"] == "0.1.0" for row in mine)
    online = {row["name"] for row in mine if row["kind"] == "strategy" and row["online"]}
    assert online == {"pbop"}
    trials = {row["name"]: row["trials"] for row in mine if row["kind"] == "suite"}
    assert trials["smoke"] == len(expand(get_suite("smoke"))) > 0
    assert all(("trials" in row) == (row["kind"] == "suite") for row in rows)


def test_list_kind_filter_and_table(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # rich would abbreviate long names otherwise
    assert cli.main(["list", "--kind", "learner", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {row["kind"] for row in rows} == {"learner"}
    assert cli.main(["list"]) == 0
    table = capsys.readouterr().out
    for names in FIRST_PARTY.values():
        for name in names:
            assert name in table
    assert "pbrl-bench" in table


def test_a_misspelt_labeller_override_is_one_line(capsys):
    line = fails_with_one_line(capsys, ["run", "--suite", "smoke", "--labeller", "determinstic"])
    assert "unknown labeller 'determinstic'" in line and "did you mean: deterministic" in line


def test_the_labeller_override_reaches_every_trial():
    from pbrl_bench.experiment.suite import expand, get_suite

    trials = expand(get_suite("smoke"), labeller="deterministic", seeds=1)
    assert trials and {t.labeller for t in trials} == {"deterministic"}


# ------------------------------------------------------------------ include


def write_suites(tmp_path: Path, **texts: str) -> dict[str, Path]:
    paths = {}
    for name, text in texts.items():
        paths[name] = tmp_path / f"{name}.yaml"
        paths[name].write_text(text)
    return paths


def test_an_included_suite_keeps_its_seeds_and_takes_overrides(tmp_path: Path):
    from pbrl_bench.experiment.suite import expand

    paths = write_suites(tmp_path, mine=GOOD.replace("seeds: 1", "seeds: 3"),
                         more=GOOD.replace("budget: 4", "budget: 6"))
    path = tmp_path / "both.yaml"
    path.write_text(f"name: both\nseeds: 1\ninclude:\n  - {paths['mine']}\n"
                    f"  - {{suite: {paths['more']}, seeds: 2, labellers: [deterministic, teacher/noisy]}}\n")
    suite = load_suite(path)
    trials = expand(suite)
    mine = [t for t in trials if t.kind == "elicitation" and t.budget == 4]
    more = [t for t in trials if t.kind == "elicitation" and t.budget == 6]
    assert sorted(t.seed for t in mine) == [0, 1, 2] and {t.labeller for t in mine} == {None}
    assert sorted((t.labeller, t.seed) for t in more) == [
        ("deterministic", 0), ("deterministic", 1), ("teacher/noisy", 0), ("teacher/noisy", 1)]
    # the references of star-mdp/paper do not depend on the budget or the labeller: once per seed
    assert sorted(t.seed for t in trials if t.kind == "references") == [0, 1, 2]
    assert len({t.trial_id for t in trials}) == len(trials)
    assert len(expand(suite, seeds=1)) == 1 + 1 + 2


def test_the_paper_suite_is_the_union_of_its_parts():
    from pbrl_bench.experiment.suite import _references_key, expand, get_suite

    def keys(trials):  # references that compute the same count once
        return {_references_key(t) if t.kind == "references" else t.trial_id for t in trials}

    parts = [expand(get_suite(name)) for name in ("paper-tabular", "paper-sepsis", "paper-minigrid",
                                                 "paper-halfcheetah", "ablations", "sweeps")]
    paper = expand(get_suite("paper"))
    assert keys(paper) == set().union(*map(keys, parts)) and len(keys(paper)) == len(paper)
    assert len(paper) == sum(map(len, parts)) - 20  # ablations' 20 Star MDP references are paper-tabular's


def test_each_trial_of_the_paper_suite_names_the_included_suite_it_comes_from():
    from pbrl_bench.experiment.suite import expand, expand_with_origins, get_suite

    paper = expand_with_origins(get_suite("paper"))
    assert [trial for trial, _ in paper] == expand(get_suite("paper"))
    origin = {trial.trial_id: name for trial, name in paper}
    for name in ("sweeps", "paper-halfcheetah"):  # no trial of theirs is another suite's first
        assert {t.trial_id for t in expand(get_suite(name))} == {i for i, o in origin.items() if o == name}
    ablations = expand(get_suite("ablations"))
    assert {origin[t.trial_id] for t in ablations if t.kind == "elicitation"} == {"ablations"}
    # ablations' Star MDP references compute paper-tabular's: they run once, as paper-tabular's
    assert not {t.trial_id for t in ablations if t.kind == "references"} & set(origin)
    assert {"paper-tabular", "paper-sepsis", "paper-minigrid", "ablations"} <= set(origin.values())


def test_the_run_record_breaks_the_trial_time_down_per_suite_and_strategy(tmp_path: Path):
    from pbrl_bench.run.runner import time_breakdown, write_run_record

    trials = pd.DataFrame({
        "trial_id": ["a", "b", "c", "d"], "env": ["sepsis", "sepsis", "gridworld", "sepsis"],
        "strategy": ["pbop", "pbop", "sim-oprl", "pbop"], "status": ["finished", "finished", "finished", "failed"],
        "time_s": [10.0, None, 2.5, 99.0]})
    breakdown = time_breakdown(trials, {"a": "paper-sepsis", "b": "paper-sepsis", "c": "paper-tabular"})
    assert breakdown["by_suite"] == {"paper-sepsis": {"trials": 2, "untimed": 1, "trial_s": 10.0},
                                     "paper-tabular": {"trials": 1, "untimed": 0, "trial_s": 2.5}}
    assert breakdown["by_strategy"]["sepsis pbop"] == {"trials": 2, "untimed": 1, "trial_s": 10.0}
    write_run_record(tmp_path, ["run"], 7.0, 4, {"commit": "aaa"}, breakdown=breakdown)
    assert json.loads((tmp_path / "run.json").read_text())["by_suite"] == breakdown["by_suite"]


@pytest.mark.parametrize("include, message", [
    ("[nowhere]", "unknown suite 'nowhere'"),
    ("[{budget: 3}]", "expected a suite name"),
    ("[{suite: smoke, budgett: 3}]", "unknown field 'budgett'"),
    ("[{suite: smoke, seeds: 0}]", "seeds must be a positive integer"),
    ("smoke", "include: expected a list"),
])
def test_a_bad_include_is_one_line(tmp_path: Path, include, message):
    path = tmp_path / "bad.yaml"
    path.write_text(f"name: bad\ninclude: {include}\n")
    with pytest.raises(SuiteError) as info:
        load_suite(path)
    assert message in str(info.value) and str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_suite_that_includes_itself_is_refused(tmp_path: Path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text(f"name: a\ninclude: [{b}]\n")
    b.write_text(f"name: b\ninclude: [{a}]\n")
    with pytest.raises(SuiteError, match="includes itself"):
        load_suite(a)


def test_a_resumed_run_keeps_the_record_of_the_run_before_it(tmp_path: Path, capsys):
    from pbrl_bench.run.runner import write_run_record

    write_run_record(tmp_path, ["run", "--suite", "smoke"], 100.0, 4, {"commit": "aaa"})
    write_run_record(tmp_path, ["run", "--suite", "smoke", "--resume"], 5.0, 4, {"commit": "bbb"}, resumed=True,
                     datasets_s=30.0)  # a fresh machine: the driver built the datasets first
    write_run_record(tmp_path, ["run", "--suite", "smoke", "--resume"], 1.0, 4, {"commit": "ccc"}, resumed=True)
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["commit"] == "ccc" and [r["commit"] for r in record["earlier"]] == ["aaa", "bbb"]
    row = dict(env="star-mdp", dataset="paper", labeller="l", learner="x", lambda_T=1.0, lambda_R=0.1,
               reward_model="mlp", termination="end", seed=0, online=False, value=0.0, stderr=0.0)
    pd.DataFrame([{**row, "strategy": "random", "n_prefs": 0, "score": 0.0, "trial_id": "r"},
                  {**row, "strategy": "s", "n_prefs": 0, "score": 0.0, "trial_id": "s"},
                  {**row, "strategy": "s", "n_prefs": 4, "score": 90.0, "trial_id": "s"}]).to_csv(
        tmp_path / "curves.csv", index=False)
    assert cli.main(["leaderboard", str(tmp_path), "--out", str(tmp_path / "board")]) == 0
    header = (tmp_path / "board.md").read_text().split("## ")[0]
    commits = [line.split("commit `")[1][:3] for line in header.splitlines() if "commit `" in line]
    assert commits[:3] == ["aaa", "bbb", "ccc"] and len(commits) == 4  # the runs', then the board's own
    assert record["pieces"] == {"count": 3, "wall_time_s": 106.0, "untimed": 0, "datasets_s": 30.0}
    assert "commit `bbb`, 4 trials, wall time 5 s, after 30 s building datasets" in header
    assert "the 3 pieces above: wall time 106 s together, plus 30 s building datasets" in header
    write_run_record(tmp_path, ["run", "--suite", "smoke"], 2.0, 4, {"commit": "ddd"})  # a fresh run: no history
    assert "earlier" not in json.loads((tmp_path / "run.json").read_text())


def test_datasets_are_built_only_for_the_trials_a_run_has_not_finished(tmp_path: Path, monkeypatch):
    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.run import dataset_builder, runner

    built = []
    monkeypatch.setattr(dataset_builder, "ensure_dataset", lambda env, variant, seed: built.append(seed))
    monkeypatch.setattr(runner, "dataset_cached", lambda env, variant, seed: seed == 2)
    trials = [TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, seed=s) for s in range(4)]
    kept = tmp_path / runner.FINISHED / trials[1].trial_id  # seed 1 finished: it replays without data
    kept.mkdir(parents=True)
    (kept / runner.DONE).write_text("{}")
    assert runner.prepare_datasets(trials, tmp_path) >= 0 and built == [0, 3]  # seed 2 is cached
    assert runner.prepare_datasets(trials) >= 0 and built == [0, 3, 0, 1, 3]


def test_missing_datasets_are_built_in_as_many_processes_as_workers(tmp_path: Path, monkeypatch, capsys):
    from pbrl_bench.api import registry
    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.experiment.datasets import dataset_cached
    from pbrl_bench.run import dataset_builder, runner

    def in_the_driver(env, variant, seed):
        raise AssertionError(f"seed {seed} was built in the driver")

    monkeypatch.setenv("PBRL_BENCH_DATA", str(tmp_path / "data"))
    monkeypatch.setattr(dataset_builder, "ensure_dataset", in_the_driver)  # the builders have the real one
    trials = [TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, seed=s) for s in (7, 8)]
    assert runner.prepare_datasets(trials, workers=2) >= 0
    env = registry.environment("star-mdp")
    assert [dataset_cached(env, "paper", s) for s in (7, 8, 9)] == [True, True, False]
    with pytest.raises(PbrlBenchError, match="unknown dataset 'nope' for environment 'star-mdp'; allowed: "):
        runner.prepare_datasets([TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, seed=9,
                                             dataset="nope")], workers=2)
    monkeypatch.undo()  # the real ensure_dataset, whose check a builder's own bad input meets
    assert dataset_builder.main(['[["star-mdp", "nope", 9, "{}"]]']) == 2
    assert capsys.readouterr().err.startswith("pbrl-bench: error: unknown dataset 'nope' for environment")


def test_a_killed_run_keeps_its_start_record_and_a_resume_lists_it(tmp_path: Path):
    from pbrl_bench.run.runner import write_run_record

    write_run_record(tmp_path, ["run", "--suite", "smoke"], None, 4, {"commit": "aaa"}, started_at="T1")
    killed = json.loads((tmp_path / "run.json").read_text())  # what a run killed here leaves
    assert killed["commit"] == "aaa" and killed["wall_time_s"] is None and killed["finished_at"] is None
    write_run_record(tmp_path, ["run", "--resume"], None, 4, {"commit": "bbb"}, resumed=True, started_at="T2")
    write_run_record(tmp_path, ["run", "--resume"], 9.0, 4, {"commit": "bbb"}, resumed=True, started_at="T2")
    record = json.loads((tmp_path / "run.json").read_text())  # the resume's own start record is replaced
    assert record["commit"] == "bbb" and record["wall_time_s"] == 9.0 and record["finished_at"]
    assert [(r["commit"], r["wall_time_s"]) for r in record["earlier"]] == [("aaa", None)]
    assert record["pieces"] == {"count": 2, "wall_time_s": 9.0, "untimed": 1, "datasets_s": 0.0}
    pd.DataFrame([{"env": "star-mdp", "dataset": "paper", "labeller": "l", "learner": "x", "lambda_T": 1.0,
                   "lambda_R": 0.1, "reward_model": "mlp", "termination": "end", "seed": 0, "online": False,
                   "value": 0.0, "stderr": 0.0, "strategy": "s", "n_prefs": 0, "score": 0.0, "trial_id": "s"}]
                 ).to_csv(tmp_path / "curves.csv", index=False)
    assert cli.main(["leaderboard", str(tmp_path), "--out", str(tmp_path / "board")]) == 0
    header = (tmp_path / "board.md").read_text().split("## ")[0]
    assert "at commit `aaa`, 4 trials, interrupted (started T1" in header
    assert "at commit `bbb`, 4 trials, wall time 9 s" in header
    assert "the 2 pieces above: wall time 9 s together, 1 of them of unknown wall time" in header
    from pbrl_bench.run.runner import provenance
    assert f"--out {tmp_path / 'board'}` at commit `{provenance()['commit']}`" in header  # the board's own


def test_provenance_ignores_changes_outside_the_code(tmp_path: Path, monkeypatch):
    import subprocess

    from pbrl_bench.run import runner

    repo = tmp_path / "repo"
    for path in ("pbrl_bench/run/runner.py", "leaderboards/board.md"):
        (repo / path).parent.mkdir(parents=True, exist_ok=True)
        (repo / path).write_text("first\n")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo)]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-qm", "c"], check=True)
    monkeypatch.setattr(runner, "__file__", str(repo / "pbrl_bench/run/runner.py"))
    commit = runner.provenance()["commit"]
    (repo / "leaderboards/board.md").write_text("a board being written\n")
    assert runner.provenance()["commit"] == commit and not commit.endswith("-dirty")
    (repo / "pbrl_bench/run/runner.py").write_text("changed code\n")
    assert runner.provenance()["commit"] == commit + "-dirty"


def test_the_progress_eta_is_this_runs_time_per_ended_trial_times_the_trials_left(monkeypatch, capsys, tmp_path):
    import pickle
    from types import SimpleNamespace

    from pbrl_bench.run import runner

    for trial in "wxyz":  # a resume: 4 of the 10 trials finished in the folder before this run
        (tmp_path / runner.FINISHED / trial).mkdir(parents=True)
        (tmp_path / runner.FINISHED / trial / runner.DONE).touch()
    (tmp_path / runner.FINISHED / "elsewhere").mkdir()  # a finished trial of another plan: not this run's
    (tmp_path / runner.FINISHED / "elsewhere" / runner.DONE).touch()
    clock = iter([0.0, 1.0, 100.0, 130.0, 160.0])  # created, unpickled, set up, two trials end
    monkeypatch.setattr(runner.time, "monotonic", lambda: next(clock))
    first = runner._ProgressCallback(set("abcdefwxyz"), tmp_path)
    bar = pickle.loads(pickle.dumps(first))  # Tune's restore brings back the first run's callback
    bar.setup()  # the run starts at 100 s
    bar.on_trial_complete(0, [], SimpleNamespace(config={"trial": {"id": "x"}}))  # a replay: not counted
    bar.on_trial_complete(0, [], SimpleNamespace(config={"trial": {"id": "a"}}))  # at 130 s: 30 s each, 5 left
    bar.on_trial_error(0, [], SimpleNamespace(config={"trial": {"id": "b"}}))  # at 160 s: 30 s each, 4 left
    bar.on_experiment_end([])
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[")]
    assert lines == ["[5/10] finished a (0 failed, ETA 150 s)", "[6/10] FAILED b (1 failed, ETA 120 s)"]
