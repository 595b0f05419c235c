"""SB3 policy networks as arrays, for sealed mode (``PolicyLearner.policy_arrays``): the worker
sends a network's parameters, the trusted process rebuilds the same network from the learner's
own settings and the learned model, and loads them (names, shapes and dtypes must match, values
be finite). No pickle and no ``torch.load`` is involved."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch


def network_arrays(network: torch.nn.Module) -> dict[str, np.ndarray]:
    """``network``'s parameters and buffers by name, as numpy arrays."""
    return {name: value.detach().cpu().numpy().copy() for name, value in network.state_dict().items()}


def load_network(network: torch.nn.Module, arrays: Mapping[str, np.ndarray]) -> torch.nn.Module:
    """``network`` with ``arrays`` loaded; ``ValueError`` (one line) for a missing, extra,
    misshapen or non-finite one."""
    state = network.state_dict()
    extra, missing = sorted(set(arrays) - set(state)), sorted(set(state) - set(arrays))
    if extra or missing:
        raise ValueError(f"parameters {', '.join((extra + missing)[:3])} do not fit the network")
    loaded = {}
    for name, value in state.items():
        array = np.asarray(arrays[name])
        expected = value.detach().cpu().numpy()
        if array.shape != expected.shape or array.dtype != expected.dtype:
            raise ValueError(f"parameter {name} of shape {array.shape} and dtype {array.dtype}, "
                             f"not {expected.shape} {expected.dtype}")
        if array.dtype.kind == "f" and not np.isfinite(array).all():
            raise ValueError(f"parameter {name} holds {array[~np.isfinite(array)][0]}")
        loaded[name] = torch.from_numpy(array)
    network.load_state_dict(loaded)
    return network


def policy_kwargs(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """The policy keyword arguments an SB3 algorithm built with ``kwargs`` passes its network."""
    out = dict(kwargs.get("policy_kwargs") or {})
    if "use_sde" in kwargs:
        out["use_sde"] = kwargs["use_sde"]
    return out


def constant(_: float) -> float:
    return 0.0
