"""Freed memory kept for reuse: a trial allocates and frees the same large tensors every step.

glibc's ``malloc`` serves a block of 32 MiB or more from a fresh ``mmap`` and returns it to the
kernel when it is freed, so every such tensor (a Sepsis transition fit's (E, R, S) logits are
about 150 MB) costs a page fault per 4 KiB page each time it is allocated. A thread other than
the main one (Ray Tune runs a trial in one) allocates from an arena of its own, which cannot
hold a block over 64 MiB at all, so there the thresholds alone change nothing: every thread is
sent to the main arena. Measured on the project's 2-core machine, a Sepsis-sized
transition-fit step takes about 3x less time when the blocks stay in the heap
(``benchmarks/allocator.py``). The arithmetic is unchanged: only where a tensor lives changes,
never what is computed.

``PBRL_BENCH_MALLOC``: ``keep`` (the default) or ``system`` (glibc's own thresholds).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

from pbrl_bench.api.errors import PbrlBenchError

M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD, M_ARENA_MAX = -1, -2, -3, -8
"""``mallopt`` parameters (glibc's ``malloc.h``)."""

KEPT = {M_ARENA_MAX: 1, M_MMAP_THRESHOLD: 1 << 30, M_TRIM_THRESHOLD: 1 << 31, M_TOP_PAD: 1 << 28}
"""One arena for every thread; blocks under 1 GiB come from the heap; up to 2 GiB freed at its
top stays mapped; the heap grows 256 MiB at a time (bytes)."""

ENVIRONMENT = {"MALLOC_ARENA_MAX": str(KEPT[M_ARENA_MAX]), "MALLOC_MMAP_THRESHOLD_": str(KEPT[M_MMAP_THRESHOLD]),
               "MALLOC_TRIM_THRESHOLD_": str(KEPT[M_TRIM_THRESHOLD]), "MALLOC_TOP_PAD_": str(KEPT[M_TOP_PAD])}
"""The same settings for the processes this one starts (Ray's workers, the sealed-worker
server), which glibc reads from their environment when they start."""

MODES = ("keep", "system")


def keep_freed_memory() -> bool:
    """Apply ``PBRL_BENCH_MALLOC`` to this process and to the processes it starts; True if
    glibc took the settings. A C library without ``mallopt`` (macOS, musl) is left as it is.

    A thread that has allocated before this call keeps its own arena: call it before starting
    threads (``run`` does, before Ray starts).
    """
    mode = os.environ.get("PBRL_BENCH_MALLOC", "keep")
    if mode not in MODES:
        raise PbrlBenchError(f"PBRL_BENCH_MALLOC is {mode!r}; allowed: {', '.join(MODES)}")
    if mode == "system":
        return False
    os.environ.update(ENVIRONMENT)
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return all(mallopt(parameter, value) == 1 for parameter, value in KEPT.items())
