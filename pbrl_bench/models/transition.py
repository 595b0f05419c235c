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
    which is what makes ``u_T`` large out of distribution.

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
    ):
        if kind not in TRANSITION_KINDS:
            raise ValueError(f"transition model must be one of {TRANSITION_KINDS}, got {kind!r}")
        self.n_states, self.n_actions = n_states, n_actions
        self.kind, self.n_members, self.hidden = kind, n_members, hidden
        self.steps, self.lr, self.bootstrap, self.seed = steps, lr, bootstrap, seed

    def fit(self, data: Trajectories) -> TabularTransitionEnsemble:
        rng = np.random.default_rng(self.seed)
        S, A, E = self.n_states, self.n_actions, self.n_members
        sas = transition_counts(data, S, A)
        weights = bootstrap_weights(len(sas), E, self.bootstrap, rng)
        counts = np.zeros((E, S, A, S), np.float32)
        for e in range(E):
            np.add.at(counts[e], (sas[:, 0], sas[:, 1], sas[:, 2]), weights[e])
        if self.kind == "counts":
            prior = rng.dirichlet(np.ones(S), size=(E, S, A)).astype(np.float32)
            self.P_ = (counts + prior) / (counts.sum(-1, keepdims=True) + 1.0)
        else:
            self.P_ = self._fit_classifier(counts, rng)
        self.mean_ = self.P_.mean(axis=0)
        self.disagreement_ = max_pairwise(self.P_, reduce_axis=-1)
        first = data.observations[:, 0].astype(int)
        self.init_ = np.bincount(first, minlength=S) / len(first)
        ended = data.lengths < data.horizon
        self.terminal_ = np.zeros(S, bool)
        self.terminal_[data.observations[ended, data.lengths[ended]].astype(int)] = True
        return self

    def _fit_classifier(self, counts: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        S, A, E = self.n_states, self.n_actions, self.n_members
        gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
        target = torch.from_numpy(counts.reshape(E, S * A, S))
        if self.kind == "linear":
            logits = torch.randn(E, S * A, S, generator=gen).requires_grad_()
            params, predict = [logits], lambda: logits
        else:
            net = EnsembleMLP(E, S + A, S, (self.hidden, self.hidden), gen)
            inputs = torch.cat(
                [
                    torch.eye(S).repeat_interleave(A, dim=0),
                    torch.eye(A).repeat(S, 1),
                ],
                dim=1,
            )
            params, predict = list(net.parameters()), lambda: net(inputs)
        total = target.sum(dim=(1, 2)).clamp(min=1.0)

        def loss() -> torch.Tensor:
            log_p = torch.log_softmax(predict(), dim=-1)
            return (-(target * log_p).sum(dim=(1, 2)) / total).sum()

        train(params, loss, self.steps, self.lr)
        with torch.no_grad():
            return torch.softmax(predict(), dim=-1).reshape(E, S, A, S).numpy()
