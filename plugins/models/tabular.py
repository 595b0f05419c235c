"""Transition ensembles for enumerable (tabular) states."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import torch

from pbrl_bench import (
    EnsembleMLP,
    Trajectories,
    bootstrap_weights,
    fit_key,
    load_cached,
    max_pairwise,
    save_atomically,
    train,
)

TransitionKind = Literal["counts", "linear", "mlp"]
TRANSITION_KINDS = ("counts", "linear", "mlp")


def transition_counts(data: Trajectories, n_states: int, n_actions: int) -> np.ndarray:
    """(M, 3) int array of the observed (s, a, s') of every decision taken."""
    mask = data.mask
    s = data.observations[:, :-1][mask]
    a = data.actions[mask]
    s_next = data.observations[:, 1:][mask]
    return np.stack([s, a, s_next], axis=1).astype(np.int64)


class LogsumexpAndPick(torch.autograd.Function):
    """``(torch.logsumexp(logits, -1), logits[:, rows, cols])`` of logits (E, R, S): (E, R) and (E, K).

    The values and the gradient are autograd's own to the bit (``tests/test_models.py`` checks
    it); only the backward differs: it builds the (E, R, S) gradient in one tensor, in place
    (``grad·exp(logits − lse)``, then the picked entries' gradients added where they sit), where
    autograd materialises the picks' gradient as a second dense (E, R, S) tensor and adds the two.
    The (row, col) pairs must be distinct, as the training targets are.
    """

    @staticmethod
    def forward(ctx, logits: torch.Tensor, rows: torch.Tensor, cols: torch.Tensor):
        lse = torch.logsumexp(logits, dim=-1)
        ctx.save_for_backward(logits, lse, rows, cols)
        return lse, logits[:, rows, cols]

    @staticmethod
    def backward(ctx, grad_lse: torch.Tensor, grad_picked: torch.Tensor):
        logits, lse, rows, cols = ctx.saved_tensors
        grad = (logits - lse.unsqueeze(-1)).exp_().mul_(grad_lse.unsqueeze(-1))
        members = torch.arange(logits.shape[0]).unsqueeze(1)
        grad.index_put_((members, rows, cols), grad_picked, accumulate=True)
        return grad, None, None


class TabularTransitionEnsemble:
    """``E`` models of ``P(s' | s, a)``, each fit on a bootstrap of the transitions.

    kind:
        ``"linear"``: a linear softmax classifier on the joint one-hot of (s, a),
            i.e. a logit table ``W[s, a, s']`` initialised N(0, 1) (paper, Star MDP).
        ``"mlp"``: one-hot(s) ⊕ one-hot(a) -> hidden -> ReLU -> hidden -> ReLU -> logits
            (paper: 2 layers, hidden 32; Gridworld, Sepsis).
        ``"counts"``: maximum likelihood counts plus one pseudo-count spread by a
            member-specific Dirichlet(1) prior, so unseen (s, a) disagree across members.
    Untrained (s, a) keep their random initialisation: members disagree there,
    which is what makes ``u_T`` large out of distribution. Training evaluates
    only the (s, a) rows present in the data (the others add nothing to the
    loss) against sparse targets; the full table is predicted once after
    training, ``chunk`` rows at a time, so memory and time per step scale with
    the data, not with S·A.

    ``fit(data, warm_start=previous)`` starts the classifiers from a previous
    fit's parameters (PbOP's refits on growing data; pass a smaller ``steps``).
    ``fit(data, cache_dir=folder)`` stores the trained parameters under a hash
    of the data and the hyper-parameters and reuses them when the same fit is
    asked again (every strategy of a seed fits the same offline model).

    Fitted attributes: ``P_`` (E, S, A, S), ``mean_`` (S, A, S), ``disagreement_``
    (S, A) max pairwise L1 distance, ``init_`` (S,) empirical start distribution,
    ``terminal_`` (S,) states where an offline episode ended early, ``visits_`` (S, A)
    how often the data took each (s, a), ``params_``
    the trained tensors of a classifier (empty for ``counts``).
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        kind: TransitionKind = "mlp",
        n_members: int = 5,
        hidden: int = 32,
        steps: int = 500,
        lr: float = 1e-2,
        bootstrap: float = 0.9,
        seed: int = 0,
        chunk: int = 1024,
    ):
        if kind not in TRANSITION_KINDS:
            raise ValueError(f"transition model must be one of {TRANSITION_KINDS}, got {kind!r}")
        self.n_states, self.n_actions = n_states, n_actions
        self.kind, self.n_members, self.hidden = kind, n_members, hidden
        self.steps, self.lr, self.bootstrap, self.seed = steps, lr, bootstrap, seed
        self.chunk = chunk

    @property
    def hyperparameters(self) -> dict:
        """Everything besides the data that determines a fit (cache keys)."""
        keys = ("n_states", "n_actions", "kind", "n_members", "hidden", "steps", "lr", "bootstrap", "seed")
        return {key: getattr(self, key) for key in keys}

    def fit(
        self,
        data: Trajectories,
        warm_start: TabularTransitionEnsemble | None = None,
        cache_dir: Path | None = None,
    ) -> TabularTransitionEnsemble:
        rng = np.random.default_rng(self.seed)
        S, A, E = self.n_states, self.n_actions, self.n_members
        sas = transition_counts(data, S, A)
        weights = bootstrap_weights(len(sas), E, self.bootstrap, rng)
        if self.kind == "counts":
            rows, row_of = np.unique(sas[:, 0] * A + sas[:, 1], return_inverse=True)
            counts = np.zeros((E, len(rows), S), np.float32)
            for e in range(E):
                np.add.at(counts[e], (row_of, sas[:, 2]), weights[e])
            P = rng.dirichlet(np.ones(S), size=(E, S * A)).astype(np.float32)
            P[:, rows] = (counts + P[:, rows]) / (counts.sum(-1, keepdims=True) + 1.0)
            self.params_: list[torch.Tensor] = []
            self._set_table(P)
        elif warm_start is not None:
            self.load(self._train(sas, weights, rng, warm_start.params_))
        else:
            key = fit_key(f"transitions-{self.kind}", self.hyperparameters, data)
            path = None if cache_dir is None else Path(cache_dir) / f"{key}.pt"
            cached = None if path is None else load_cached(path)
            if cached is not None:
                self.load(cached)
            else:
                self.load(self._train(sas, weights, rng, None))
                if path is not None:
                    save_atomically(self.params_, path)
        self._set_data_statistics(data)
        return self

    def load(self, params: list[torch.Tensor]) -> TabularTransitionEnsemble:
        """Set the classifier's parameters and predict the table from them.

        ``fit`` finishes with this; a cached fit restores a model with it
        (then ``_set_data_statistics`` still needs the data).
        """
        self.params_ = [p.detach().clone() for p in params]
        self._set_table(self._predict(self.params_))
        return self

    def _set_table(self, P: np.ndarray) -> None:
        S, A, E = self.n_states, self.n_actions, self.n_members
        self.P_ = P.reshape(E, S, A, S)
        self.mean_ = self.P_.mean(axis=0)
        self.disagreement_ = max_pairwise(self.P_, reduce_axis=-1)

    def _set_data_statistics(self, data: Trajectories) -> None:
        S = self.n_states
        first = data.observations[:, 0].astype(int)
        self.init_ = np.bincount(first, minlength=S) / len(first)
        ended = data.lengths < data.horizon
        self.terminal_ = np.zeros(S, bool)
        self.terminal_[data.observations[ended, data.lengths[ended]].astype(int)] = True
        mask = data.mask
        self.visits_ = np.zeros((S, self.n_actions), np.int64)
        np.add.at(self.visits_, (data.observations[:, :-1][mask].astype(int), data.actions[mask].astype(int)), 1)

    def _initial_params(self, rng: np.random.Generator) -> list[torch.Tensor]:
        S, A, E = self.n_states, self.n_actions, self.n_members
        gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
        if self.kind == "linear":
            return [torch.randn(E, S * A, S, generator=gen)]
        net = EnsembleMLP(E, S + A, S, (self.hidden, self.hidden), gen)
        return [p.detach() for p in (*net.weights, *net.biases)]

    def _logits(self, params: list[torch.Tensor], rows: torch.Tensor) -> torch.Tensor:
        """Logits (E, N, S) of rows (N,) of ``s·A + a``."""
        if self.kind == "linear":
            return params[0][:, rows]
        half = len(params) // 2
        return one_hot_forward(params[:half], params[half:], rows, self.n_states, self.n_actions)

    def _train(
        self,
        sas: np.ndarray,
        weights: np.ndarray,
        rng: np.random.Generator,
        init: list[torch.Tensor] | None,
    ) -> list[torch.Tensor]:
        """Fit on transitions (M, 3) with bootstrap multiplicities (E, M); return the parameters.

        Only the R distinct (s, a) rows of the data enter the loss; the targets
        are the K distinct (row, s') pairs with per-member weights (E, K), so
        the cross-entropy is ``Σ_r n_r·logsumexp(logits_r) − Σ_k w_k·logit_k``.
        """
        A = self.n_actions
        start = self._initial_params(rng) if init is None else init
        pairs, pair_of = np.unique(np.stack([sas[:, 0] * A + sas[:, 1], sas[:, 2]], 1), axis=0,
                                   return_inverse=True)
        rows, row_of_pair = np.unique(pairs[:, 0], return_inverse=True)
        pair_w = np.stack([np.bincount(pair_of.ravel(), w, len(pairs)) for w in weights])
        row_w = np.stack([np.bincount(row_of_pair, w, len(rows)) for w in pair_w])
        pair_w, row_w = torch.from_numpy(pair_w).float(), torch.from_numpy(row_w).float()
        observed = torch.from_numpy(rows)
        pair_row, pair_next = torch.from_numpy(row_of_pair), torch.from_numpy(pairs[:, 1])
        total = row_w.sum(dim=1).clamp(min=1.0)
        if self.kind == "linear":
            table = start[0].clone()
            trained = [table[:, observed].clone().requires_grad_()]
            logits_of = lambda: trained[0]  # noqa: E731
        else:
            trained = [p.clone().requires_grad_() for p in start]
            logits_of = lambda: self._logits(trained, observed)  # noqa: E731

        def loss() -> torch.Tensor:
            lse, picked = LogsumexpAndPick.apply(logits_of(), pair_row, pair_next)
            nll = (row_w * lse).sum(1) - (pair_w * picked).sum(1)
            return (nll / total).sum()

        train(trained, loss, self.steps, self.lr)
        if self.kind == "linear":
            table[:, observed] = trained[0].detach()
            return [table]
        return [p.detach() for p in trained]

    def _predict(self, params: list[torch.Tensor]) -> np.ndarray:
        """P (E, S·A, S) of every row, ``chunk`` rows at a time."""
        S, A, E = self.n_states, self.n_actions, self.n_members
        P = np.empty((E, S * A, S), np.float32)
        with torch.no_grad():
            for start in range(0, S * A, self.chunk):
                index = torch.arange(start, min(start + self.chunk, S * A))
                P[:, start : start + len(index)] = torch.softmax(self._logits(params, index), -1).numpy()
        return P


def one_hot_forward(
    weights: list[torch.Tensor], biases: list[torch.Tensor], rows: torch.Tensor, n_states: int, n_actions: int
) -> torch.Tensor:
    """An ensemble MLP on ``one-hot(s) ⊕ one-hot(a)`` for rows (N,) of ``s·A + a`` -> (E, N, out).

    weights[i]: (E, in, out), biases[i]: (E, 1, out). The first layer of a
    one-hot input is a sum of two weight rows, so the (N, S + A) inputs are never built.
    """
    first_w, first_b = weights[0], biases[0]
    x = first_w[:, rows // n_actions] + first_w[:, n_states + rows % n_actions] + first_b
    for w, b in zip(weights[1:], biases[1:]):
        x = torch.baddbmm(b, torch.relu(x), w)
    return x
