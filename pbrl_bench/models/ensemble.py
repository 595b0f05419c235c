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
