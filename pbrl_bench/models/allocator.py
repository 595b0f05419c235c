"""Freed memory kept for reuse: a trial allocates and frees the same large tensors every step.

glibc's ``malloc`` serves a block of 32 MiB or more from a fresh ``mmap`` and returns it to the
kernel when it is freed, so every such tensor (a Sepsis transition fit's (E, R, S) logits are
about 150 MB) costs a page fault per 4 KiB page each time it is allocated. Measured on the
project's 2-core machine, a Sepsis-sized transition-fit step takes about 3x less time when the
blocks stay in the heap (``benchmarks/allocator.py``). The arithmetic is unchanged: only where
a tensor lives changes, never what is computed.

``PBRL_BENCH_MALLOC``: ``keep`` (the default) or ``system`` (glibc's own thresholds).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

from pbrl_bench.api.errors import PbrlBenchError

M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
"""``mallopt`` parameters (glibc's ``malloc.h``)."""

KEPT = {M_MMAP_THRESHOLD: 1 << 30, M_TRIM_THRESHOLD: 1 << 31, M_TOP_PAD: 1 << 28}
"""Blocks under 1 GiB come from the heap; up to 2 GiB freed at its top stays mapped; the heap
grows 256 MiB at a time (bytes)."""

MODES = ("keep", "system")


def malloc_mode() -> str:
    """This process's ``PBRL_BENCH_MALLOC`` (``keep`` when unset)."""
    return os.environ.get("PBRL_BENCH_MALLOC", "keep")


def keep_freed_memory(mode: str | None = None) -> bool:
    """Apply ``mode`` (default: ``malloc_mode()``) to this process; True if glibc's thresholds
    were changed. A C library without ``mallopt`` (macOS, musl) is left as it is.

    The sealed-worker server starts without the harness's variables, so it is given its
    parent's mode (``sealed/forkserver.py``) and its workers inherit the thresholds.
    """
    mode = malloc_mode() if mode is None else mode
    if mode not in MODES:
        raise PbrlBenchError(f"PBRL_BENCH_MALLOC is {mode!r}; allowed: {', '.join(MODES)}")
    if mode == "system":
        return False
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return all(mallopt(parameter, value) == 1 for parameter, value in KEPT.items())
