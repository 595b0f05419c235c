"""Every command ends quietly when the reader of its output goes away (``pbrl-bench list | head``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pbrl_bench.run.cli import PIPE_CLOSED


@pytest.mark.parametrize("argv", [["list", "--json"], ["list"], ["--help"], ["run", "--help"],
                                  ["datasets", "build", "star-mdp"]])
def test_a_closed_pipe_ends_the_command_quietly(argv):
    """The reader closes stdout before the command writes anything: no traceback, no warning.
    ``--help`` ends 0 or ``PIPE_CLOSED``: argparse swallows a failed write of its help when the
    text overflows the buffer, and the closed pipe shows only at the final flush otherwise."""
    child = subprocess.Popen([sys.executable, "-m", "pbrl_bench", *argv], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    child.stdout.close()
    stderr = child.stderr.read().decode()
    assert child.wait(timeout=120) in ((0, PIPE_CLOSED) if "--help" in argv else (PIPE_CLOSED,)), stderr
    assert stderr == ""


def test_head_of_the_listing_is_quiet():
    """Through a real shell pipeline, with a listing longer than the pipe's buffer."""
    result = subprocess.run(
        f"for i in 1 2 3 4 5 6 7 8; do {sys.executable} -m pbrl_bench list --json; done | head -c 10",
        shell=True, capture_output=True, text=True, timeout=300,
    )
    assert len(result.stdout) == 10 and result.stderr == ""
