"""Reward ensembles fit by Bradley–Terry likelihood on preferences."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch

from pbrl_bench.models.ensemble import EnsembleMLP, bootstrap_weights, max_pairwise, train

RewardKind = Literal["linear", "mlp"]
REWARD_KINDS = ("linear", "mlp")


class RewardEnsemble:
    """``E`` reward models ``R_i(features)``, each fit on a bootstrap of the preferences.

    kind: ``"linear"`` (no bias: a constant is not identifiable from preferences)
    or ``"mlp"`` (2 hidden ReLU layers of width ``hidden``). Before any
    preference the members keep their random initialisation. Every ``fit``
    restarts from that initialisation, so a fit depends only on the data and
    the bootstrap draw.
    """

    def __init__(
        self,
        feature_dim: int,
        kind: RewardKind = "mlp",
        n_members: int = 5,
        hidden: int = 32,
        steps: int = 300,
        lr: float = 1e-2,
        weight_decay: float = 1e-4,
        bootstrap: float = 0.9,
        seed: int = 0,
    ):
        if kind not in REWARD_KINDS:
            raise ValueError(f"reward model must be one of {REWARD_KINDS}, got {kind!r}")
        self.feature_dim, self.kind, self.n_members = feature_dim, kind, n_members
        self.steps, self.lr, self.weight_decay, self.bootstrap = steps, lr, weight_decay, bootstrap
        gen = torch.Generator().manual_seed(seed)
        layers = () if kind == "linear" else (hidden, hidden)
        self.net_ = EnsembleMLP(n_members, feature_dim, 1, layers, gen, bias=kind != "linear")
        self._init_state = {k: v.clone() for k, v in self.net_.state_dict().items()}
        self.n_preferences_ = 0

    def fit(
        self,
        first: np.ndarray,
        first_mask: np.ndarray,
        second: np.ndarray,
        second_mask: np.ndarray,
        labels: np.ndarray,
        rng: np.random.Generator,
    ) -> RewardEnsemble:
        """first, second: (N, H, F) step features; masks (N, H); labels (N,) 1 = first preferred."""
        self.net_.load_state_dict(self._init_state)
        n = len(labels)
        self.n_preferences_ = n
        if n == 0:
            return self
        weights = torch.from_numpy(bootstrap_weights(n, self.n_members, self.bootstrap, rng))
        f1, f2 = torch.as_tensor(first, dtype=torch.float32), torch.as_tensor(second, dtype=torch.float32)
        m1, m2 = torch.as_tensor(first_mask, dtype=torch.float32), torch.as_tensor(second_mask, dtype=torch.float32)
        y = torch.as_tensor(labels, dtype=torch.float32)

        def loss() -> torch.Tensor:
            logits = self._returns(f1, m1) - self._returns(f2, m2)
            nll = torch.nn.functional.binary_cross_entropy_with_logits(
                logits, y.expand_as(logits), reduction="none"
            )
            return ((weights * nll).sum(dim=1) / weights.sum(dim=1)).sum()

        train(list(self.net_.parameters()), loss, self.steps, self.lr, self.weight_decay)
        return self

    def _returns(self, feats: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        n, h, f = feats.shape
        steps = self.net_(feats.reshape(n * h, f)).reshape(self.n_members, n, h)
        return (steps * mask).sum(dim=-1)

    def step_rewards(self, feats: np.ndarray) -> np.ndarray:
        """feats: (..., F) -> (E, ...) reward of each member."""
        flat = torch.as_tensor(feats, dtype=torch.float32).reshape(-1, self.feature_dim)
        with torch.no_grad():
            out = self.net_(flat)[..., 0].numpy()
        return out.reshape(self.n_members, *feats.shape[:-1])

    def returns(self, feats: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """feats: (N, H, F), mask: (N, H) -> (E, N) predicted return of each member."""
        return (self.step_rewards(feats) * mask[None]).sum(axis=-1)

    @staticmethod
    def reward_uncertainty(member_rewards: np.ndarray) -> np.ndarray:
        """u_R: (E, ...) -> (...) max pairwise |R_i - R_j|."""
        return max_pairwise(member_rewards)

    @staticmethod
    def preference_uncertainty(first_returns: np.ndarray, second_returns: np.ndarray) -> np.ndarray:
        """u_P: (E, N), (E, N) -> (N,) max pairwise gap of the members' P(first ≻ second)."""
        p = 0.5 * (1.0 + np.tanh(0.5 * (first_returns - second_returns)))
        return max_pairwise(p)
