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

ARGS = ["run", "--suite", "smoke", "--env", "star-mdp", "--seeds", "2", "--budget", "8", "--workers", "1"]
N_TRIALS = 2 * (7 + 1)  # seeds × (strategies + references)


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
