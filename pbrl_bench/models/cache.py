"""Caches that can't lie: a key from the data and the hyper-parameters, atomic writes, and a content
hash and version stamp checked on every load.

A fit cache is one JSON header line (format, harness version, payload length and SHA-256) and the
``torch.save`` payload. A file that fails any check (truncated, bit-flipped, half-written, written by
another version or by an older harness without a header) is reported in one warning line, deleted,
and treated as missing, so the caller fits again and writes a fresh one.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.version import __version__

if TYPE_CHECKING:
    import torch

log = logging.getLogger(__name__)
CACHE_FORMAT = 1
"""Bump when a change alters what a cached dataset or fit holds: every older cache is then rebuilt."""
_CHUNK = 1 << 20


def stamp() -> dict[str, Any]:
    """What a cache must have been written by: this cache format and this harness version."""
    return {"format": CACHE_FORMAT, "pbrl_bench": __version__}


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes, read in 1 MiB chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while chunk := handle.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def fit_key(prefix: str, hyperparameters: dict, data: Trajectories) -> str:
    """Cache name of a fit: ``prefix`` and a hash of the hyper-parameters and the data arrays
    (integer arrays as int64, float arrays as float64, so continuous data is hashed whole)."""
    digest = hashlib.sha1(json.dumps(hyperparameters, sort_keys=True).encode())
    for array in (data.observations, data.actions, data.lengths):
        dtype = np.float64 if np.issubdtype(np.asarray(array).dtype, np.floating) else np.int64
        digest.update(np.ascontiguousarray(array, dtype=dtype).tobytes())
    return f"{prefix}-{digest.hexdigest()[:16]}"


def save_atomically(params: list[torch.Tensor], path: Path) -> None:
    """Write header and payload to a temporary name and rename, so concurrent trials never read
    half a file."""
    import torch  # here, not at the top: reading a suite or a dataset's name needs no torch

    buffer = io.BytesIO()
    torch.save(params, buffer)
    payload = buffer.getvalue()
    header = {**stamp(), "bytes": len(payload), "sha256": hashlib.sha256(payload).hexdigest()}
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f"{path.name}.{os.getpid()}.partial")
    with open(partial, "wb") as handle:
        handle.write(json.dumps(header).encode() + b"\n" + payload)
    os.replace(partial, path)


def load_cached(path: Path) -> list[torch.Tensor] | None:
    """The parameters ``save_atomically`` wrote to ``path``; ``None`` when there is none or when
    it fails a check (then it is reported in one line and deleted)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    problem = _check(raw)
    if problem is None:
        import torch

        try:
            return torch.load(io.BytesIO(raw.split(b"\n", 1)[1]), weights_only=True)
        except Exception as exc:  # a payload that hashes right but does not load: still never used
            problem = f"payload does not load ({type(exc).__name__})"
    log.warning("fit cache %s: %s; fitting again", path, problem)
    path.unlink(missing_ok=True)
    return None


def _check(raw: bytes) -> str | None:
    """What is wrong with a cache file's bytes, or ``None``."""
    line, sep, payload = raw.partition(b"\n")
    try:
        header = json.loads(line) if sep else None
    except ValueError:
        header = None
    if not isinstance(header, dict):
        return "no pbrl-bench header (written by an older version, or not a cache)"
    written = {k: header.get(k) for k in stamp()}
    if written != stamp():
        return f"written by {written}, this is {stamp()}"
    if header.get("bytes") != len(payload):
        return f"truncated or padded ({len(payload)} of {header.get('bytes')} bytes)"
    if header.get("sha256") != hashlib.sha256(payload).hexdigest():
        return "content hash differs (corrupted)"
    return None
