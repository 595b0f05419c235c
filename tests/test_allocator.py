"""PBRL_BENCH_MALLOC: glibc's thresholds set or left, the arithmetic unchanged, bad values one line."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from pbrl_bench.models.allocator import ENVIRONMENT, keep_freed_memory
from pbrl_bench.run.cli import main

FIT = """
import hashlib, resource, threading, numpy as np, pbrl_bench, torch
from pbrl_bench.models.allocator import keep_freed_memory
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
torch.set_num_threads(1)  # as in trials: the sums of more threads can come in another order
print(keep_freed_memory())
rng = np.random.default_rng(0)
obs = rng.integers(0, 600, (600, 11))
data = pbrl_bench.Trajectories(observations=obs, actions=rng.integers(0, 8, (600, 10)), lengths=np.full(600, 10),
                               source="offline")
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
before = faults()
fits = []
fit = threading.Thread(target=lambda: fits.append(TabularTransitionEnsemble(600, 8, steps=6).fit(data)))
fit.start(); fit.join()  # in a thread of its own, as Ray Tune runs a trial
print(hashlib.sha256(fits[0].P_.tobytes()).hexdigest())
print(faults() - before)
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
    """A 6-step transition fit (its (E, R, S) logits are about 41 MB, over glibc's 32 MiB and over
    a thread arena's 64 MiB with their gradients) in a thread of a fresh process per mode: under
    ``keep`` glibc takes the settings and the fit's freed blocks are reused, not mapped afresh
    (the page faults over the fit), and the fitted tables are the same bytes. The heap's growth
    is not a measure: where the imports left its top, the 256 MiB pad can already hold the fit."""
    outs = {}
    for mode in ("system", "keep"):
        clean = {name: value for name, value in os.environ.items() if name not in ENVIRONMENT}  # conftest's
        done = subprocess.run([sys.executable, "-c", FIT], capture_output=True, text=True, check=True,
                              env={**clean, "PBRL_BENCH_MALLOC": mode})
        outs[mode] = done.stdout.split()
    assert outs["system"][0] == "False" and outs["keep"][0] == "True"
    assert outs["system"][1] == outs["keep"][1]
    # measured here: about 107,000 minor faults under keep and 425,000 under system (94,600 and
    # 239,200 at 3 steps: under system every step maps its blocks afresh)
    assert int(outs["keep"][2]) < int(outs["system"][2]) / 2


def test_keep_reaches_the_processes_this_one_starts(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ray's workers and the sealed-worker server read glibc's settings from their environment."""
    monkeypatch.setenv("PBRL_BENCH_MALLOC", "keep")
    for name in ENVIRONMENT:
        monkeypatch.delenv(name, raising=False)
    keep_freed_memory()
    shown = subprocess.run([sys.executable, "-c", "import os; print(os.environ.get('MALLOC_ARENA_MAX'))"],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert shown == "1" and all(os.environ[name] == value for name, value in ENVIRONMENT.items())
