"""PBRL_BENCH_MALLOC: glibc's thresholds set or left, the arithmetic unchanged, bad values one line."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from pbrl_bench.models.allocator import keep_freed_memory
from pbrl_bench.run.cli import main

FIT = """
import hashlib, numpy as np, pbrl_bench, torch
torch.set_num_threads(1)  # as in trials: the sums of more threads can come in another order
from pbrl_bench.models.allocator import keep_freed_memory
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
print(keep_freed_memory())
rng = np.random.default_rng(0)
obs = rng.integers(0, 600, (600, 11))
data = pbrl_bench.Trajectories(observations=obs, actions=rng.integers(0, 8, (600, 10)), lengths=np.full(600, 10),
                               source="offline")
model = TabularTransitionEnsemble(600, 8, steps=3).fit(data)
print(hashlib.sha256(model.P_.tobytes()).hexdigest())
"""


def test_a_bad_mode_is_one_line_and_exit_2(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.setenv("PBRL_BENCH_MALLOC", "jemalloc")
    assert main(["list"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "PBRL_BENCH_MALLOC is 'jemalloc'" in err and "keep, system" in err


def test_system_leaves_glibc_as_it_is(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PBRL_BENCH_MALLOC", "system")
    assert keep_freed_memory() is False


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_keep_changes_where_tensors_live_not_what_is_computed() -> None:
    """A transition fit (its (E, R, S) logits are about 55 MB, over glibc's 32 MiB) in a fresh process
    per mode: glibc takes the thresholds under ``keep``, and the fitted tables are the same bytes."""
    outs = {}
    for mode in ("system", "keep"):
        done = subprocess.run([sys.executable, "-c", FIT], capture_output=True, text=True, check=True,
                              env={**os.environ, "PBRL_BENCH_MALLOC": mode})
        outs[mode] = done.stdout.split()
    assert outs["system"][0] == "False" and outs["keep"][0] == "True"
    assert outs["system"][1] == outs["keep"][1]
