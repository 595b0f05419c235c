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


@pytest.fixture(scope="session", autouse=True)
def pbrl_bench_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every dataset of the session is built into one fresh temporary cache.

    Set in ``os.environ`` before any dataset is built, so subprocesses (the CLI,
    Ray workers) inherit it too.
    """
    path = tmp_path_factory.mktemp("pbrl-bench-data")
    saved = {key: os.environ.get(key) for key in ("PBRL_BENCH_DATA", "MINARI_DATASETS_PATH")}
    os.environ["PBRL_BENCH_DATA"] = str(path)
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    yield path
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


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
