"""Shared fixtures: a session-wide dataset cache and helpers for the CLI tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from pbrl_bench.models.allocator import keep_freed_memory

torch.set_num_threads(1)  # tiny models: threads only contend on a 2-core machine (as in trials)
keep_freed_memory()  # as in trials

REPO = Path(__file__).resolve().parents[1]


DATA_VARIABLES = ("PBRL_BENCH_DATA", "MINARI_DATASETS_PATH")


@pytest.fixture(scope="session", autouse=True)
def pbrl_bench_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every dataset and cached fit of the session is built into one fresh temporary cache,
    shared by the session's ``pytest-xdist`` workers (a build holds a lock per dataset, so
    the two build each dataset once between them).

    Set in ``os.environ`` before any dataset is built, so subprocesses (the CLI,
    Ray workers) inherit it too. Tests that damage the cache take their own (:func:`private_data`).
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):  # the workers' temporary folders share the session's
        path = tmp_path_factory.getbasetemp().parent / "pbrl-bench-data"
        path.mkdir(exist_ok=True)
    else:
        path = tmp_path_factory.mktemp("pbrl-bench-data")
    with pytest.MonkeyPatch.context() as patch:
        for key in DATA_VARIABLES:
            patch.setenv(key, str(path))
        yield path


@pytest.fixture(scope="module")
def private_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A dataset cache of the module's own, for tests that damage datasets or fits on purpose
    (in the shared one they would hit the other worker's tests)."""
    path = tmp_path_factory.mktemp("private-data")
    with pytest.MonkeyPatch.context() as patch:
        for key in DATA_VARIABLES:
            patch.setenv(key, str(path))
        yield path


def _run_cli(*args: str, env: dict[str, str] | None = None, timeout: float = 600,
             cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pbrl_bench", *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env={**os.environ, **(env or {})},
        cwd=cwd,
    )


@pytest.fixture
def run_cli():
    """``run_cli(*args, env=None, cwd=None)``: ``python -m pbrl_bench.run.cli ARGS`` in a
    subprocess with the session's environment (plus ``env``); returns the ``CompletedProcess``."""
    return _run_cli


@pytest.fixture(scope="module")
def run_cli_module():
    """:func:`run_cli` for module-scoped fixtures."""
    return _run_cli
