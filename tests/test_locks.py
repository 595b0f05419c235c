"""One run per output folder: a second run is refused naming the holder's pid; a killed run's
lock is taken over."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from pbrl_bench import PbrlBenchError
from pbrl_bench.run.runner import LOCK, lock_output

HOLD = """
import sys, time
from pbrl_bench.run.runner import lock_output
with lock_output(sys.argv[1]):
    print("held", flush=True)
    time.sleep(600)
"""


def _holder(folder) -> subprocess.Popen:
    """A process holding ``folder``'s lock (it says so once it does)."""
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    return holder


def test_a_second_run_on_a_folder_in_use_is_exit_2_naming_the_holder(run_cli, tmp_path):
    out = tmp_path / "run"
    holder = _holder(out)
    try:
        result = run_cli("run", "--suite", "smoke", "--env", "star-mdp", "--output", out)
        assert result.returncode == 2
        assert result.stderr.splitlines() == [result.stderr.strip()]
        assert f"pid {holder.pid}" in result.stderr and str(out) in result.stderr
        assert sorted(p.name for p in out.iterdir()) == [LOCK]  # nothing else written
        with pytest.raises(PbrlBenchError, match=f"pid {holder.pid}"):
            with lock_output(out):
                pass
    finally:
        holder.kill()
        holder.wait()


def test_the_lock_of_a_killed_run_is_taken_over(tmp_path):
    out = tmp_path / "run"
    holder = _holder(out)
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait()
    assert (out / LOCK).read_text().strip() == str(holder.pid)  # left behind
    with lock_output(out):
        assert (out / LOCK).read_text().strip() == str(os.getpid())
    with lock_output(out):  # released on exit, taken again
        pass
