"""Reward ensembles fit by Bradley–Terry likelihood on preferences."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch

from pbrl_bench.models.ensemble import EnsembleMLP, bootstrap_weights, train

RewardKind = Literal["linear", "mlp"]
REWARD_KINDS = ("linear", "mlp")
RefitMode = Literal["warm", "fixed", "restart"]
REFIT_MODES = ("warm", "fixed", "restart")


class RewardEnsemble:
    """``E`` reward models ``R_i(features)``, each fit on a bootstrap of the preferences.

    kind: ``"linear"`` (no bias: a constant is not identifiable from preferences)
    or ``"mlp"`` (2 hidden ReLU layers of width ``hidden``). Each member's output
    is ``scale · g_i(features)``; with ``scale`` the environment's reward bound,
    the untrained members disagree on the scale of plausible rewards (a prior
    in reward units) rather than on the ±1/√F scale of a fresh network.

    Every ``fit`` runs ``steps`` full-batch Adam steps on the bootstrap-weighted
    Bradley–Terry loss plus ``anchor/N · ‖θ_i − θ_i⁰‖²`` (anchored ensembles:
    MAP under a Gaussian prior centred on each member's own initialisation
    θ_i⁰). The anchor keeps the maximum-likelihood rewards finite when the
    labels separate the data, and keeps the members apart where no preference
    says anything. ``n_fits`` counts the fits (caches of reward tables are
    keyed on it).

    refit: how a ``fit`` on a longer list of preferences relates to the last one.

    - ``"warm"`` (default): ``fit`` is handed all preferences so far, and the
      ones it has seen are recognised as the leading ``n_seen`` rows (the
      list only grows by appending; a ``fit`` whose leading rows differ from
      the seen ones starts over as if on a fresh ensemble). Each preference's
      multiplicity in member ``i``'s bootstrap is drawn once, when it first
      arrives, as ``Poisson(bootstrap)`` (the online bootstrap: ``ceil(b·n)``
      draws with replacement give each datum a ``Binomial(ceil(b·n), 1/n) ≈
      Poisson(b)`` multiplicity), and kept for every later fit; the
      parameters continue from the previous fit's. A member may hold no
      preference at all in its bootstrap (probability ``exp(-b·n)``); it then
      keeps its prior θ_i⁰. Consecutive fits differ only by the new
      preferences, so rewards of features no preference constrains stay
      where they were instead of being redrawn from the prior.
    - ``"fixed"``: the bootstrap weights as ``"warm"``, but every ``fit``
      starts from θ⁰ (a fit then depends on the preferences and their
      weights only, not on the fits before it).
    - ``"restart"``: every ``fit`` starts from θ⁰ and draws a new bootstrap of
      all preferences (``ceil(bootstrap · N)`` indices with replacement per
      member, :func:`bootstrap_weights`).

    Either way randomness comes only from the ``rng`` passed to ``fit`` (and
    the initialisation from ``seed``).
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
        refit: RefitMode = "warm",
    ):
        if kind not in REWARD_KINDS:
            raise ValueError(f"reward model must be one of {REWARD_KINDS}, got {kind!r}")
        if refit not in REFIT_MODES:
            raise ValueError(f"refit must be one of {REFIT_MODES}, got {refit!r}")
        self.feature_dim, self.kind, self.n_members = feature_dim, kind, n_members
        self.steps, self.lr, self.anchor, self.bootstrap = steps, lr, anchor, bootstrap
        self.scale, self.refit = scale, refit
        gen = torch.Generator().manual_seed(seed)
        layers = () if kind == "linear" else (hidden, hidden)
        self.net_ = EnsembleMLP(n_members, feature_dim, 1, layers, gen, bias=kind != "linear")
        self._init_state = {k: v.clone() for k, v in self.net_.state_dict().items()}
        self.n_fits = 0
        # the preferences of the last fit (warm and fixed refits) and their (E, N) bootstrap multiplicities
        self._seen: tuple[np.ndarray, ...] = ()
        self.weights_ = np.zeros((n_members, 0), dtype=np.float32)

    @property
    def n_seen(self) -> int:
        """Number of preferences in the last fit (whose bootstrap weights ``weights_`` holds)."""
        return self.weights_.shape[1]

    def _prepare(self, data: tuple[np.ndarray, ...], rng: np.random.Generator) -> np.ndarray:
        """Set the parameters a fit on ``data`` starts from; return its (E, N) bootstrap multiplicities."""
        n = len(data[-1])
        if self.refit == "restart":
            self.net_.load_state_dict(self._init_state)
            self.weights_ = (bootstrap_weights(n, self.n_members, self.bootstrap, rng) if n
                             else self.weights_[:, :0])
            return self.weights_
        k = self.n_seen
        if self.refit == "fixed":
            self.net_.load_state_dict(self._init_state)
        if n < k or not all(np.array_equal(new[:k], old) for new, old in zip(data, self._seen)):
            # not an extension of the preferences seen so far: start over
            self.net_.load_state_dict(self._init_state)
            self.weights_, self._seen, k = self.weights_[:, :0], (), 0
        if n > k:
            fresh = rng.poisson(self.bootstrap, size=(self.n_members, n - k)).astype(np.float32)
            self.weights_ = np.concatenate([self.weights_, fresh], axis=1)
            self._seen = tuple(np.array(a, copy=True) for a in data)
        return self.weights_

    def fit(
        self,
        first: np.ndarray,
        first_mask: np.ndarray,
        second: np.ndarray,
        second_mask: np.ndarray,
        labels: np.ndarray,
        rng: np.random.Generator,
    ) -> RewardEnsemble:
        """first, second: (N, H, F) step features; masks (N, H); labels (N,) in [0, 1]: 1 = first
        preferred, 0.5 equal (no NaN: skipped queries are left out).

        Warm refits expect the preferences of the previous fit as the leading rows. When no
        trajectory has a step (the oracle cut every one at its first step), the labels say
        nothing about any reward and the members stay as they are.
        """
        if not np.isfinite(labels).all():
            raise ValueError("labels must be numbers in [0, 1]; skipped queries (NaN) must be left out "
                             "of the fit")
        self.n_fits += 1
        n = len(labels)
        weights_np = self._prepare((first, first_mask, second, second_mask, labels), rng)
        if n == 0 or not (first_mask.any() or second_mask.any()):
            return self
        weights = torch.from_numpy(weights_np)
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
        # a member whose bootstrap holds no preference (possible with Poisson weights) keeps its prior
        totals = weights.sum(dim=1).clamp_min(1.0)

        def loss() -> torch.Tensor:
            per_row = self.scale * self.net_(inputs)[..., 0]
            returns = torch.zeros(self.n_members, 2 * n).index_add_(1, owner_t, per_row[:, row_t])
            logits = returns[:, :n] - returns[:, n:]
            nll = torch.nn.functional.binary_cross_entropy_with_logits(
                logits, y.expand_as(logits), reduction="none"
            )
            fit = ((weights * nll).sum(dim=1) / totals).sum()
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
