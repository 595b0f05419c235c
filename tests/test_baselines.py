"""``run --baselines``: which archives serve as the baselines of a run, the one-line refusals naming
what differs, and the replay that catches a harness whose curves moved."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from pbrl_bench.api import registry
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.readings import describe, resolve_readings
from pbrl_bench.experiment.suite import expand, load_suite
from pbrl_bench.run import baselines
from pbrl_bench.run.cli import main
from pbrl_bench.trial.loop import run_trial

SUITE = {"name": "tiny", "seeds": 2, "labeller": "bradley-terry", "learner": "tabular-dp",
         "strategies": ["oprl-uniform"], "experiments": [{"env": "star-mdp", "budget": 8}]}


@pytest.fixture
def suite_file(tmp_path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(SUITE))
    return path


def _archive(folder: Path, suite_file: Path, curves: bool = False) -> Path:
    """An archive of the tiny suite: every trial's config and a one-row curve naming its readings
    (with ``curves``, its real curve)."""
    for config in expand(load_suite(suite_file)):
        trial = folder / "finished" / config.trial_id
        trial.mkdir(parents=True)
        if curves:
            run_trial(config, trial_dir=trial)
        else:
            (trial / "config.yaml").write_text(yaml.safe_dump(config.to_dict()))
            ran = describe(resolve_readings(config.readings, registry.environment(config.env)))
            (trial / "curve.csv").write_text(f'n_prefs,score,value,readings\n0,0.0,0.0,"{ran}"\n')
        (trial / "DONE").write_text("")
    return folder


def test_an_archive_of_the_same_suite_serves_every_baseline_and_reference(tmp_path, suite_file):
    folder = _archive(tmp_path / "archive", suite_file)
    found = baselines.match(folder, expand(load_suite(suite_file)))
    assert sorted(c.strategy for c, _ in found.trials) == ["oprl-uniform"] * 2 + ["references"] * 2
    assert all(path.parent == folder / "finished" for _, path in found.trials)


@pytest.mark.parametrize(("overrides", "message"), [
    (dict(budget=4), "its oprl-uniform trials on star-mdp differ in budget (archive 8, this run 4)"),
    (dict(seeds=3), "it holds no seed 2 of references on star-mdp (its seeds: 0–1)"),
    (dict(strategies=["sim-oprl"]), "it holds no sim-oprl trial on star-mdp (it has oprl-uniform, references): "
                                    "another suite definition"),
    (dict(readings={"oracle_cut": "feasible"}),
     "differ in readings (archive {}, this run {'oracle_cut': 'feasible'})"),
])
def test_an_archive_that_differs_is_refused_naming_what_differs(tmp_path, suite_file, overrides, message):
    folder = _archive(tmp_path / "archive", suite_file)
    with pytest.raises(PbrlBenchError, match="cannot serve as the baselines of this run") as caught:
        baselines.match(folder, expand(load_suite(suite_file), **overrides))
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_an_archive_of_another_environment_or_no_archive_is_refused(tmp_path, suite_file):
    other = tmp_path / "grid.yaml"
    other.write_text(yaml.safe_dump({**SUITE, "experiments": [{"env": "gridworld", "budget": 8}]}))
    folder = _archive(tmp_path / "archive", suite_file)
    with pytest.raises(PbrlBenchError, match="holds no trial of environment gridworld \\(it has star-mdp\\)"):
        baselines.match(folder, expand(load_suite(other)))
    with pytest.raises(PbrlBenchError, match="not a run archive"):
        baselines.match(tmp_path, expand(load_suite(suite_file)))


def test_the_replay_passes_an_unchanged_curve_and_refuses_a_moved_one(tmp_path, suite_file):
    folder = _archive(tmp_path / "archive", suite_file, curves=True)
    found = baselines.match(folder, expand(load_suite(suite_file)))
    ((replayed, readings),) = baselines.replay(found, sealed=False).values()
    assert "oracle_cut=" in readings and set(found.curves({"star-mdp": "now"})["readings"]) == {"now"}
    assert replayed.startswith("star-mdp_paper_oprl-uniform_bradley-terry_seed")
    path = folder / "finished" / replayed / "curve.csv"
    curve = pd.read_csv(path)
    curve.loc[curve.index[-1], "score"] += 1e-9  # as if the archive's code had computed another score
    curve.to_csv(path, index=False)
    with pytest.raises(PbrlBenchError, match=f"the harness now gives {replayed} another curve than the archive's "
                                             "\\(score differs"):
        baselines.replay(found, sealed=False)


def test_the_cli_refuses_in_one_line_before_running_anything(tmp_path, suite_file, capsys):
    folder = _archive(tmp_path / "archive", suite_file)
    out = tmp_path / "run"
    assert main(["run", "--suite", str(suite_file), "--strategy", "sim-oprl", "--baselines", str(folder),
                 "--budget", "4", "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "differ in budget (archive 8, this run 4)" in err
    assert main(["run", "--suite", str(suite_file), "--baselines", str(folder), "--output", str(out)]) == 2
    assert "pass exactly one --strategy, got 0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_a_strategy_runs_alone_and_is_ranked_against_the_archive(tmp_path, capsys):
    suite_file = tmp_path / "five.yaml"
    suite_file.write_text(yaml.safe_dump({**SUITE, "seeds": 5, "batch_size": 4,
                                          "experiments": [{"env": "star-mdp", "budget": 4}]}))
    run, archive, mine = tmp_path / "run", tmp_path / "archive", tmp_path / "mine"
    assert main(["run", "--suite", str(suite_file), "--workers", "1", "--output", str(run)]) == 0
    assert main(["archive", str(run), str(archive)]) == 0
    capsys.readouterr()
    assert main(["run", "--suite", str(suite_file), "--strategy", "oprl-uncertainty", "--baselines", str(archive),
                 "--workers", "1", "--output", str(mine)]) == 0
    out = capsys.readouterr().out
    assert "replayed to the archived curve" in out and "5/5 trials finished" in out  # its own 5 trials only
    assert set(pd.read_csv(mine / "curves.csv")["strategy"]) == {"oprl-uncertainty"}
    board = (mine / "board.md").read_text()
    assert board.startswith(f"# oprl-uncertainty against {archive}")
    assert "## oprl-uncertainty against the baselines" in board and "## Aggregates across tasks" in board
    verdicts = pd.read_csv(mine / "board.csv")
    assert set(verdicts["baseline"]) == {"oprl-uniform"} and len(verdicts) == 4  # one per measure
    assert set(verdicts["verdict"]) <= {"ahead", "behind", "no difference", "inconclusive"}
    assert (mine / "board-star-mdp-paper.png").is_file()
