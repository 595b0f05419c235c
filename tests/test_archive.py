"""A run's archive is small, regenerates its board, and resumes on a machine without the run folder."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.run.cli import main
from pbrl_bench.run.runner import run_trials

pytestmark = pytest.mark.slow


def _trials(seeds: int) -> list[TrialConfig]:
    return [TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, batch_size=4, seed=s)
            for s in range(seeds)]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> tuple[Path, pd.DataFrame]:
    """A run folder of two finished trials and their curves."""
    run = tmp_path_factory.mktemp("runs") / "demo"
    first = run_trials(_trials(2), run, workers=1, progress=False, sealed=False)
    assert (first.trials["status"] == "finished").all()
    return run, first.curves


def test_an_archive_gives_the_runs_board_and_resumes_without_rerunning(finished_run, tmp_path, capsys):
    run, curves = finished_run
    assert main(["archive", str(run), str(tmp_path / "results" / "demo")]) == 0
    assert "2 of 2 planned trials (complete)" in capsys.readouterr().out
    archived = tmp_path / "results" / "demo"
    assert not (archived / "tune").exists() and not list(archived.rglob("queries.jsonl"))
    pd.testing.assert_frame_equal(pd.read_csv(archived / "curves.csv"), pd.read_csv(run / "curves.csv"))
    assert main(["leaderboard", str(run)]) == 0
    from_run = capsys.readouterr().out
    assert main(["leaderboard", str(archived)]) == 0
    assert capsys.readouterr().out == from_run

    # a fresh machine: the archive copied back under runs/, one seed more, --resume
    again = tmp_path / "fresh" / "demo"
    shutil.copytree(archived, again)
    more = run_trials(_trials(3), again, workers=1, progress=False, sealed=False, resume=True)
    assert (more.trials["status"] == "finished").all() and more.curves["trial_id"].nunique() == 3
    for trial in _trials(2):  # replayed from the archive: a rerun would have written its query log
        assert not (again / "finished" / trial.trial_id / "queries.jsonl").exists()
    assert (again / "finished" / _trials(3)[2].trial_id / "queries.jsonl").exists()
    old = more.curves[more.curves["seed"] < 2].reset_index(drop=True)
    pd.testing.assert_frame_equal(old, curves.reset_index(drop=True), check_dtype=False)


def test_an_incomplete_archive_says_so_on_its_board(finished_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(finished_run[0], run)
    planned = [t.trial_id for t in _trials(3)]  # as if the driver had been killed before seed 2 ran
    (run / "plan.json").write_text(json.dumps(sorted(planned)))
    archived = tmp_path / "archive"
    assert main(["archive", str(run), str(archived)]) == 0
    assert "2 of 3 planned trials (incomplete: 1 trials to go)" in capsys.readouterr().out
    assert not (archived / "curves.csv").exists()
    out = tmp_path / "board"
    assert main(["leaderboard", str(archived), "--out", str(out)]) == 0
    assert "incomplete: 2 of its 3 planned trials" in out.with_suffix(".md").read_text()


def test_an_incomplete_board_counts_only_the_latest_runs_planned_trials(finished_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished_run[0], run)
    planned = [t.trial_id for t in _trials(3)[1:]]  # a later piece: seeds 1 and 2; seed 0 ran before
    (run / "plan.json").write_text(json.dumps(sorted(planned)))
    archived = tmp_path / "archive"
    assert main(["archive", str(run), str(archived)]) == 0
    out = tmp_path / "board"
    assert main(["leaderboard", str(archived), "--out", str(out)]) == 0
    board = out.with_suffix(".md").read_text()
    assert "incomplete: 1 of its 2 planned trials" in board
    assert "It also holds 1 finished trials of its earlier runs" in board


def test_a_complete_later_piece_archives_the_curves_of_the_earlier_pieces_too(finished_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished_run[0], run)
    (run / "plan.json").write_text(json.dumps([_trials(2)[1].trial_id]))  # the last piece ran seed 1
    archived = tmp_path / "archive"
    assert main(["archive", str(run), str(archived)]) == 0
    curves = pd.read_csv(archived / "curves.csv")
    assert sorted(curves["trial_id"].unique()) == sorted(t.trial_id for t in _trials(2))


def test_archiving_a_folder_without_finished_trials_is_one_line(tmp_path, capsys):
    assert main(["archive", str(tmp_path), str(tmp_path / "dest")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no finished trial" in err[0]
