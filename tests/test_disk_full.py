"""Disk full: a run whose --output fills up stops with one line naming the folder; its finished
trials are intact, and --resume after space is freed completes the run. Needs a tmpfs mount
(root with CAP_SYS_ADMIN); skipped otherwise."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench.api.references import REFERENCE_ROWS

pytestmark = pytest.mark.heavy

ARGS = ["run", "--suite", "smoke", "--env", "star-mdp", "--seeds", "1", "--budget", "8", "--workers", "1",
        "--strategy", "oprl-uniform", "--strategy", "oprl-uncertainty", "--strategy", "sim-oprl",
        "--strategy", "sim-oprl/no-optimism", "--retries", "0"]


@pytest.fixture
def small_disk(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(mount)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(folder: Path) -> Path:
    """Write zeros into ``folder`` until the file system is full, to the last byte."""
    ballast = folder / "ballast"
    with open(ballast, "wb", buffering=0) as handle:
        for size in (1 << 20, 1 << 12, 1):
            try:
                while True:
                    handle.write(b"\0" * size)
            except OSError:
                pass
    return ballast


def _finished(output: Path) -> dict[str, float]:
    return {p.parent.name: p.stat().st_mtime for p in (output / "finished").glob("*/DONE")}


def test_a_full_disk_stops_the_run_in_one_line_and_resume_completes_it(small_disk):
    output = small_disk / "run"
    cli = [sys.executable, "-m", "pbrl_bench", *ARGS, "--output", str(output)]
    driver = subprocess.Popen(cli, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 900
    while len(_finished(output)) < 2 and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    ballast = _fill(small_disk)
    before = _finished(output)
    stderr = driver.communicate(timeout=900)[1]
    assert 2 <= len(before) < 5, "the disk should have filled mid-run"
    assert driver.returncode in (1, 2), stderr[-3000:]
    assert "Traceback" not in stderr, stderr[-6000:]
    last = stderr.strip().splitlines()[-1]
    assert str(output) in last or "FAILED" in last, stderr[-3000:]
    curves = {t: (output / "finished" / t / "curve.csv").read_text() for t in before}
    for trial in before:  # whole: 3 checkpoints (0, 4, 8), or a references trial's row per reference
        assert len(pd.read_csv(output / "finished" / trial / "curve.csv")) in (3, len(REFERENCE_ROWS))

    ballast.unlink()
    resumed = subprocess.run([*cli, "--resume"], capture_output=True, text=True, timeout=900)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    after = _finished(output)
    assert len(after) == 5, (resumed.stdout[-1500:], (output / "trials.csv").read_text()[-3000:])
    for trial, mtime in before.items():
        assert after[trial] == mtime, f"{trial} was redone"
        assert (output / "finished" / trial / "curve.csv").read_text() == curves[trial]
    assert (pd.read_csv(output / "trials.csv")["status"] == "finished").all()
