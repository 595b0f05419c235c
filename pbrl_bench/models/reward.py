"""Reward ensembles fit by Bradley–Terry likelihood on preferences."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch

from pbrl_bench.models.ensemble import EnsembleMLP, bootstrap_weights, train

RewardKind = Literal["linear", "mlp"]
REWARD_KINDS = ("linear", "mlp")


class RewardEnsemble:
    """``E`` reward models ``R_i(features)``, each fit on a bootstrap of the preferences.

    kind: ``"linear"`` (no bias: a constant is not identifiable from preferences)
    or ``"mlp"`` (2 hidden ReLU layers of width ``hidden``). Each member's output
    is ``scale · g_i(features)``; with ``scale`` the environment's reward bound,
    the untrained members disagree on the scale of plausible rewards (a prior
    in reward units) rather than on the ±1/√F scale of a fresh network.

    Every ``fit`` restarts from the members' initialisation and minimises the
    bootstrap-weighted Bradley–Terry loss plus ``anchor/N · ‖θ_i − θ_i⁰‖²``
    (anchored ensembles: MAP under a Gaussian prior centred on each member's
    own initialisation). The anchor keeps the maximum-likelihood rewards
    finite when the labels separate the data, and keeps the members apart
    where no preference says anything. ``n_fits`` counts the fits (caches of
    reward tables are keyed on it).
    """

    def __init__(
        self,
        feature_dim: int,
        kind: RewardKind = "mlp",
        n_members: int = 5,
        hidden: int = 32,
        steps: int = 300,
        lr: float = 1e-2,
        anchor: float = 1.0,
        bootstrap: float = 0.9,
        scale: float = 1.0,
        seed: int = 0,
    ):
        if kind not in REWARD_KINDS:
            raise ValueError(f"reward model must be one of {REWARD_KINDS}, got {kind!r}")
        self.feature_dim, self.kind, self.n_members = feature_dim, kind, n_members
        self.steps, self.lr, self.anchor, self.bootstrap = steps, lr, anchor, bootstrap
        self.scale = scale
        gen = torch.Generator().manual_seed(seed)
        layers = () if kind == "linear" else (hidden, hidden)
        self.net_ = EnsembleMLP(n_members, feature_dim, 1, layers, gen, bias=kind != "linear")
        self._init_state = {k: v.clone() for k, v in self.net_.state_dict().items()}
        self.n_fits = 0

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
        self.n_fits += 1
        self.net_.load_state_dict(self._init_state)
        n = len(labels)
        if n == 0:
            return self
        weights = torch.from_numpy(bootstrap_weights(n, self.n_members, self.bootstrap, rng))
        # Evaluate the members once per distinct step feature and sum into returns:
        # (2N·H, F) steps -> U unique rows, each step a (trajectory, row) index.
        steps = np.concatenate([first[first_mask], second[second_mask]])
        unique, row = np.unique(steps.reshape(len(steps), -1), axis=0, return_inverse=True)
        owner = np.concatenate([np.nonzero(first_mask)[0], n + np.nonzero(second_mask)[0]])
        inputs = torch.as_tensor(unique, dtype=torch.float32)
        row_t, owner_t = torch.as_tensor(row.ravel()), torch.as_tensor(owner)
        y = torch.as_tensor(labels, dtype=torch.float32)
        params = list(self.net_.parameters())
        anchors = [self._init_state[k] for k, _ in self.net_.named_parameters()]

        def loss() -> torch.Tensor:
            per_row = self.scale * self.net_(inputs)[..., 0]
            returns = torch.zeros(self.n_members, 2 * n).index_add_(1, owner_t, per_row[:, row_t])
            logits = returns[:, :n] - returns[:, n:]
            nll = torch.nn.functional.binary_cross_entropy_with_logits(
                logits, y.expand_as(logits), reduction="none"
            )
            fit = ((weights * nll).sum(dim=1) / weights.sum(dim=1)).sum()
            prior = sum(((p - p0) ** 2).sum() for p, p0 in zip(params, anchors))
            return fit + self.anchor / n * prior

        train(params, loss, self.steps, self.lr)
        return self

    def step_rewards(self, feats: np.ndarray) -> np.ndarray:
        """feats: (..., F) -> (E, ...) reward of each member."""
        flat = torch.as_tensor(feats, dtype=torch.float32).reshape(-1, self.feature_dim)
        with torch.no_grad():
            out = self.scale * self.net_(flat)[..., 0].numpy()
        return out.reshape(self.n_members, *feats.shape[:-1])

    def returns(self, feats: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """feats: (N, H, F), mask: (N, H) -> (E, N) predicted return of each member."""
        return (self.step_rewards(feats) * mask[None]).sum(axis=-1)
