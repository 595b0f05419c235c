"""An interrupted run resumes: only the missing trials run, no finished one is lost or redone."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.slow

ARGS = ["run", "--suite", "smoke", "--env", "star-mdp", "--strategy", "oprl-uniform", "--strategy", "sim-oprl",
        "--seeds", "3", "--budget", "8", "--workers", "1"]
N_TRIALS = 3 * (2 + 1)  # seeds × (strategies + references)


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from pbrl_bench.run.cli import main; sys.exit(main())", *args]


def _done(output: Path) -> dict[str, float]:
    return {p.parent.name: p.stat().st_mtime for p in (output / "tune").glob("*/DONE")}


def test_killed_run_resumes_without_redoing_finished_trials(tmp_path):
    output = tmp_path / "run"
    driver = subprocess.Popen(
        _cli(*ARGS, "--output", str(output)), start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 240
    while len(_done(output)) < 3 and time.monotonic() < deadline and driver.poll() is None:
        time.sleep(0.2)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    before = _done(output)
    assert 3 <= len(before) < N_TRIALS, "the run should have been killed midway"
    curves_before = {t: (output / "tune" / t / "curve.csv").read_text() for t in before}

    resumed = subprocess.run(
        _cli(*ARGS, "--output", str(output), "--resume"), capture_output=True, text=True, timeout=400
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f"of {N_TRIALS} trials to run" in resumed.stdout
    counts = [line.split("]")[0] for line in resumed.stdout.splitlines() if line.startswith("[")]
    assert counts[0] == f"[{len(before) + 1}/{N_TRIALS}" and counts[-1] == f"[{N_TRIALS}/{N_TRIALS}"
    after = _done(output)
    assert len(after) == N_TRIALS
    for trial, mtime in before.items():
        assert after[trial] == mtime, f"{trial} was redone"
        assert (output / "tune" / trial / "curve.csv").read_text() == curves_before[trial]
    trials = pd.read_csv(output / "trials.csv")
    assert len(trials) == N_TRIALS and (trials["status"] == "finished").all()
    curves = pd.read_csv(output / "curves.csv")
    assert curves["trial_id"].nunique() == N_TRIALS

    again = subprocess.run(
        _cli(*ARGS, "--output", str(output), "--resume"), capture_output=True, text=True, timeout=120
    )
    assert again.returncode == 0
    assert "nothing to resume" in again.stdout
    assert _done(output) == after


def test_a_resume_with_more_trials_runs_the_new_ones_and_replays_the_old(tmp_path):
    """``--resume`` with more seeds than the folder's run: Ray Tune's saved state knows only the
    first run's trials (restoring it ran none of the new ones and reported success), so the
    experiment starts again and the finished trials replay from ``finished/``."""
    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.run.runner import run_trials

    def trials(seeds: int) -> list[TrialConfig]:
        return [TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, batch_size=4, seed=s)
                for s in range(seeds)]

    first = run_trials(trials(1), tmp_path, workers=1, progress=False, sealed=False)
    assert first.trials["status"].tolist() == ["finished"]
    kept = (tmp_path / "finished" / trials(1)[0].trial_id / "DONE").stat().st_mtime
    more = run_trials(trials(2), tmp_path, workers=1, progress=False, sealed=False, resume=True)
    assert sorted(more.trials["trial_id"]) == sorted(t.trial_id for t in trials(2))
    assert (more.trials["status"] == "finished").all() and more.curves["trial_id"].nunique() == 2
    assert (tmp_path / "finished" / trials(1)[0].trial_id / "DONE").stat().st_mtime == kept  # not redone
    first_curve = first.curves.drop(columns=["trial_id"]).reset_index(drop=True)
    again = more.curves[more.curves["seed"] == 0].drop(columns=["trial_id"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(first_curve, again, check_dtype=False)
    ran = first.trials.set_index("trial_id")["time_s"]
    replayed = more.trials.set_index("trial_id")["time_s"]
    assert ran.notna().all() and replayed[ran.index].tolist() == ran.tolist()  # the replay keeps its time
