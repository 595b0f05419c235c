"""Caches of fitted models: a key from the data and the hyper-parameters, atomic writes."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import torch

from pbrl_bench.api.trajectories import Trajectories


def fit_key(prefix: str, hyperparameters: dict, data: Trajectories) -> str:
    """Cache name of a fit: ``prefix`` and a hash of the hyper-parameters and the data arrays."""
    digest = hashlib.sha1(json.dumps(hyperparameters, sort_keys=True).encode())
    for array in (data.observations, data.actions, data.lengths):
        digest.update(np.ascontiguousarray(array, dtype=np.int64).tobytes())
    return f"{prefix}-{digest.hexdigest()[:16]}"


def save_atomically(params: list[torch.Tensor], path: Path) -> None:
    """Write to a temporary name and rename, so concurrent trials never read half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f"{path.name}.{os.getpid()}.partial")
    torch.save(params, partial)
    os.replace(partial, path)
