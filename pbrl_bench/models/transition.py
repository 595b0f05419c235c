"""Transition ensembles for enumerable (tabular) states."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch

from pbrl_bench.models.ensemble import EnsembleMLP, bootstrap_weights, max_pairwise, train
from pbrl_bench.trajectories import Trajectories

TransitionKind = Literal["counts", "linear", "mlp"]
TRANSITION_KINDS = ("counts", "linear", "mlp")


def transition_counts(data: Trajectories, n_states: int, n_actions: int) -> np.ndarray:
    """(M, 3) int array of the observed (s, a, s') of every decision taken."""
    mask = data.mask
    s = data.observations[:, :-1][mask]
    a = data.actions[mask]
    s_next = data.observations[:, 1:][mask]
    return np.stack([s, a, s_next], axis=1).astype(np.int64)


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
    loss); the full table is predicted once after training, ``chunk`` rows at a
    time, so memory and time per step scale with the data, not with S·A.

    Fitted attributes: ``P_`` (E, S, A, S), ``mean_`` (S, A, S), ``disagreement_``
    (S, A) max pairwise L1 distance, ``init_`` (S,) empirical start distribution,
    ``terminal_`` (S,) states where an offline episode ended early.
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

    def fit(self, data: Trajectories) -> TabularTransitionEnsemble:
        rng = np.random.default_rng(self.seed)
        S, A, E = self.n_states, self.n_actions, self.n_members
        sas = transition_counts(data, S, A)
        weights = bootstrap_weights(len(sas), E, self.bootstrap, rng)
        # Only the R distinct (s, a) of the data carry counts: rows (R,) of s·A + a.
        rows, row_of = np.unique(sas[:, 0] * A + sas[:, 1], return_inverse=True)
        counts = np.zeros((E, len(rows), S), np.float32)
        for e in range(E):
            np.add.at(counts[e], (row_of, sas[:, 2]), weights[e])
        if self.kind == "counts":
            P = rng.dirichlet(np.ones(S), size=(E, S * A)).astype(np.float32)
            P[:, rows] = (counts + P[:, rows]) / (counts.sum(-1, keepdims=True) + 1.0)
        else:
            P = self._fit_classifier(rows, counts, rng)
        self.P_ = P.reshape(E, S, A, S)
        self.mean_ = self.P_.mean(axis=0)
        self.disagreement_ = max_pairwise(self.P_, reduce_axis=-1)
        first = data.observations[:, 0].astype(int)
        self.init_ = np.bincount(first, minlength=S) / len(first)
        ended = data.lengths < data.horizon
        self.terminal_ = np.zeros(S, bool)
        self.terminal_[data.observations[ended, data.lengths[ended]].astype(int)] = True
        return self

    def _fit_classifier(self, rows: np.ndarray, counts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Train on the observed rows (R,) with counts (E, R, S); return P (E, S·A, S).

        Unobserved rows add nothing to the loss, so training on the observed
        rows alone is the full-table fit; the whole table is predicted once at
        the end, ``chunk`` rows at a time.
        """
        S, A, E = self.n_states, self.n_actions, self.n_members
        gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
        target = torch.from_numpy(counts)
        observed = torch.from_numpy(rows)
        if self.kind == "linear":
            table = torch.randn(E, S * A, S, generator=gen)
            logits = table[:, observed].requires_grad_()
            params, predict = [logits], lambda: logits
        else:
            net = EnsembleMLP(E, S + A, S, (self.hidden, self.hidden), gen)
            params, predict = list(net.parameters()), lambda: one_hot_forward(net, observed, S, A)
        total = target.sum(dim=(1, 2)).clamp(min=1.0)

        def loss() -> torch.Tensor:
            log_p = torch.log_softmax(predict(), dim=-1)
            return (-(target * log_p).sum(dim=(1, 2)) / total).sum()

        train(params, loss, self.steps, self.lr)
        P = np.empty((E, S * A, S), np.float32)
        with torch.no_grad():
            if self.kind == "linear":
                table[:, observed] = logits
            for start in range(0, S * A, self.chunk):
                index = torch.arange(start, min(start + self.chunk, S * A))
                chunk = table[:, index] if self.kind == "linear" else one_hot_forward(net, index, S, A)
                P[:, start : start + len(index)] = torch.softmax(chunk, dim=-1).numpy()
        return P


def one_hot_forward(net: EnsembleMLP, rows: torch.Tensor, n_states: int, n_actions: int) -> torch.Tensor:
    """``net(one-hot(s) ⊕ one-hot(a))`` for rows (N,) of ``s·A + a`` -> logits (E, N, S).

    The first layer of a one-hot input is a sum of two weight rows, so the
    (N, S + A) inputs are never built.
    """
    first_w, first_b = net.weights[0], net.biases[0]
    x = first_w[:, rows // n_actions] + first_w[:, n_states + rows % n_actions] + first_b
    for w, b in zip(net.weights[1:], net.biases[1:]):
        x = torch.baddbmm(b, torch.relu(x), w)
    return x
