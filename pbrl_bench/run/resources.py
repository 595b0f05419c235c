"""The resource guard: a local run whose trials would need more memory than the machine has
available is refused before anything starts.

The estimate is :data:`RAY_MB` for the driver and Ray's own processes plus, for as many trials
as run at once (``--workers``, else every CPU, and never more than there are trials), the
largest of the trials' ``Environment.trial_memory_mb`` figures.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

from pbrl_bench.api import registry
from pbrl_bench.api.environment import UNDECLARED_TRIAL_MB
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.config import TrialConfig

RAY_MB = 1000
"""The driver and Ray's own processes (GCS, raylet, agents, log monitor), MiB: their summed
resident memory peaked at 864 MiB in a one-worker Star MDP run (``docs/architecture.md``)."""


def trial_mb(env_name: str) -> int:
    """The memory figure of one trial of ``env_name``, MiB."""
    declared = registry.environment(env_name).trial_memory_mb
    return UNDECLARED_TRIAL_MB if declared is None else declared


def available_mb() -> float:
    """Memory this machine can give without swapping, MiB: ``MemAvailable``, within the limit of
    this process's cgroup (a container's share) where it has one."""
    try:
        meminfo = Path("/proc/meminfo").read_text()
        available = next(int(line.split()[1]) / 1024 for line in meminfo.splitlines()
                         if line.startswith("MemAvailable:"))
    except (OSError, StopIteration):  # not Linux
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 2**20
    try:
        group = Path("/proc/self/cgroup").read_text().strip().splitlines()[0].split(":", 2)[2]
        folder = Path("/sys/fs/cgroup") / group.lstrip("/")
        limit = (folder / "memory.max").read_text().strip()
        if limit != "max":
            used = int((folder / "memory.current").read_text())
            available = min(available, (int(limit) - used) / 2**20)
    except (OSError, IndexError, ValueError):  # no cgroup v2 memory controller
        pass
    return available


def check_memory(trials: list[TrialConfig], workers: int | None) -> None:
    """Raise a one-line :class:`PbrlBenchError` when ``trials`` run ``workers`` at a time (default:
    every CPU) would need more memory than :func:`available_mb`; the line names the figures."""
    slots = min(workers or os.cpu_count() or 1, len(trials))
    per_trial = {env: trial_mb(env) for env in {t.env for t in trials}}
    figures = sorted(((per_trial[t.env], t.env) for t in trials), reverse=True)[:slots]
    needed = RAY_MB + sum(mb for mb, _ in figures)
    available = available_mb()
    if needed <= available:
        return
    per_env = ", ".join(f"{n} × {env} ({mb} MiB each)" for (mb, env), n in Counter(figures).items())
    raise PbrlBenchError(
        f"not enough memory: {slots} trials at a time need about {needed} MiB ({per_env}, plus "
        f"{RAY_MB} MiB for Ray), and {available:.0f} MiB is available; lower --workers, or pass "
        "--force to run anyway"
    )
