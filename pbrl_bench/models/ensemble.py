"""A vectorised ensemble of MLPs: all members in one batched forward pass."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import nn


class EnsembleMLP(nn.Module):
    """``E`` independent MLPs ``in_dim -> hidden... -> out_dim`` with ReLU, batched.

    ``hidden=()`` gives a linear model. Members are initialised from
    ``generator`` (PyTorch's default uniform fan-in init).
    """

    def __init__(
        self,
        n_members: int,
        in_dim: int,
        out_dim: int,
        hidden: Sequence[int],
        generator: torch.Generator,
        bias: bool = True,
    ):
        super().__init__()
        dims = [in_dim, *hidden, out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for d_in, d_out in zip(dims[:-1], dims[1:]):
            bound = 1.0 / np.sqrt(d_in)
            w = (torch.rand(n_members, d_in, d_out, generator=generator) * 2 - 1) * bound
            self.weights.append(nn.Parameter(w))
            b = (torch.rand(n_members, 1, d_out, generator=generator) * 2 - 1) * bound
            self.biases.append(nn.Parameter(b if bias else torch.zeros_like(b), requires_grad=bias))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (N, in_dim) shared or (E, N, in_dim) per member -> (E, N, out_dim)."""
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(len(self.weights[0]), -1, -1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = torch.relu(x)
        return x


def bootstrap_weights(n: int, n_members: int, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """(E, n) multiplicities of each datum in each member's bootstrap.

    Each member draws ``ceil(fraction * n)`` indices with replacement.
    """
    size = max(1, int(np.ceil(fraction * n)))
    draws = rng.integers(0, n, size=(n_members, size))
    return np.stack([np.bincount(d, minlength=n) for d in draws]).astype(np.float32)


def train(
    params: Sequence[torch.Tensor],
    loss_fn: Callable[[], torch.Tensor],
    steps: int,
    lr: float,
    weight_decay: float = 0.0,
) -> float:
    """Full-batch Adam for ``steps`` steps on the summed member losses; returns the last loss."""
    optimiser = torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)
    loss = torch.zeros(())
    for _ in range(steps):
        optimiser.zero_grad()
        loss = loss_fn()
        loss.backward()
        optimiser.step()
    return float(loss.detach())


def max_pairwise(values: np.ndarray, reduce_axis: int | None = None) -> np.ndarray:
    """Max over member pairs of |v_i - v_j|, optionally summed (L1) over ``reduce_axis``.

    values: (E, ...) -> (...), or with ``reduce_axis`` (an axis of one member's array)
    that axis summed away. Pairs are visited one at a time through a single
    buffer of one member's size, so (5, 1440, 8, 1440) float32 needs one extra
    66 MB buffer, not an (E, E, ...) array.
    """
    best = None
    buffer = np.empty_like(values[0]) if len(values) > 1 else None
    for i in range(len(values)):
        for j in range(i + 1, len(values)):
            diff = np.abs(np.subtract(values[i], values[j], out=buffer), out=buffer)
            if reduce_axis is not None:
                diff = diff.sum(axis=reduce_axis)
            best = np.array(diff) if best is None else np.maximum(best, diff, out=best)
    if best is None:
        shape = values.shape[1:]
        if reduce_axis is not None:
            shape = np.delete(np.asarray(shape), reduce_axis)
        return np.zeros(tuple(shape))
    return best
