"""Transition ensembles for factored discrete observations (MiniGrid's compact state)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from pbrl_bench import (
    EnsembleMLP,
    PbrlBenchError,
    Trajectories,
    fit_key,
    inverse_cdf,
    max_pairwise,
    save_atomically,
)

N_MOVES = 3
"""Moves a factor can make in one step: −1, 0, +1 (cyclic in the factor's size)."""


def transitions_of(data: Trajectories) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """obs (M, F), actions (M,), next obs (M, F) and ends (M,) bool of every decision taken.

    ``ends`` marks the last decision of an episode that stopped before the horizon.
    """
    mask = data.mask
    t = np.broadcast_to(np.arange(data.horizon), mask.shape)
    ends = (t == data.lengths[:, None] - 1) & (data.lengths < data.horizon)[:, None]
    return (data.observations[:, :-1][mask], data.actions[mask], data.observations[:, 1:][mask], ends[mask])


class FactoredTransitionEnsemble:
    """``E`` models of the next factored observation, each fit on a bootstrap of the transitions.

    An observation is ``F`` integer factors with sizes ``nvec``. Each factor moves
    by at most one per step (cyclically: a direction 3 -> 0 is a move of +1), so a
    member predicts, from one-hot(factors) ⊕ one-hot(action) through an MLP
    (``hidden`` × 2, ReLU), a categorical over the move {−1, 0, +1} of every
    factor (``F`` heads of 3) and a Bernoulli "the episode ends after this step".
    Factors are predicted independently given (s, a). ``joint`` groups of factors
    (e.g. ``((0, 1),)``: the agent's cell) add the one-hot of their joint value to
    the input, so the MLP can tell apart what is particular to a combination
    (a wall cell) without learning an interaction. Training is minibatch Adam
    (``steps`` × ``batch_size`` per member); the first layer of a one-hot input is
    a sum of weight rows, so inputs are never built.

    u_T (``disagreement``): max pairwise over members of the summed L1 distances
    of the factors' move distributions plus the L1 distance of the end
    Bernoullis (an upper bound on the L1 distance of the joint distributions).

    Fitted attributes: ``params_`` (trained tensors), ``init_`` (N0, F) start
    observations of the data (the empirical start distribution).
    """

    def __init__(
        self,
        nvec: Sequence[int],
        n_actions: int,
        joint: Sequence[Sequence[int]] = (),
        n_members: int = 5,
        hidden: int = 32,
        steps: int = 3000,
        batch_size: int = 1024,
        lr: float = 3e-3,
        bootstrap: float = 0.9,
        seed: int = 0,
    ):
        self.nvec = np.asarray(nvec, dtype=np.int64)
        self.joint = tuple(tuple(int(f) for f in group) for group in joint)
        self.n_actions, self.n_members, self.hidden = n_actions, n_members, hidden
        self.steps, self.batch_size, self.lr = steps, batch_size, lr
        self.bootstrap, self.seed = bootstrap, seed
        sizes = [*self.nvec.tolist(), *(int(np.prod(self.nvec[list(g)])) for g in self.joint), n_actions]
        self._offsets = torch.from_numpy(np.concatenate([[0], np.cumsum(sizes)[:-1]]))
        self._in_dim = int(sum(sizes))
        self._out_dim = N_MOVES * len(self.nvec) + 1

    @property
    def hyperparameters(self) -> dict:
        """Everything besides the data that determines a fit (cache keys)."""
        return {
            "nvec": self.nvec.tolist(), "joint": self.joint, "n_actions": self.n_actions,
            "n_members": self.n_members,
            "hidden": self.hidden, "steps": self.steps, "batch_size": self.batch_size, "lr": self.lr,
            "bootstrap": self.bootstrap, "seed": self.seed,
        }

    def moves(self, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(M, F) move class 0/1/2 (−1/0/+1) of each factor; raises if a factor jumps further."""
        moves = (next_obs - obs + 1) % self.nvec
        if (moves >= N_MOVES).any():
            row, factor = np.argwhere(moves >= N_MOVES)[0]
            raise PbrlBenchError(
                f"factored transition model: factor {factor} moves from {obs[row, factor]} to "
                f"{next_obs[row, factor]} in one step; only moves of -1, 0 or +1 are allowed"
            )
        return moves

    def fit(
        self,
        data: Trajectories,
        warm_start: FactoredTransitionEnsemble | None = None,
        cache_dir: Path | None = None,
    ) -> FactoredTransitionEnsemble:
        """Fit on every decision of ``data`` (N, H+1, F); see the class docstring."""
        obs, actions, next_obs, ends = transitions_of(data)
        moves = self.moves(obs, next_obs)
        self.init_ = data.observations[:, 0].copy()
        path = None
        if cache_dir is not None and warm_start is None:
            path = Path(cache_dir) / f"{fit_key('factored-transitions', self.hyperparameters, data)}.pt"
            if path.exists():
                self.params_ = torch.load(path)
                return self
        rng = np.random.default_rng(self.seed)
        gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
        net = EnsembleMLP(self.n_members, self._in_dim, self._out_dim, (self.hidden, self.hidden), gen)
        start = warm_start.params_ if warm_start is not None else [*net.weights, *net.biases]
        params = [p.detach().clone().requires_grad_() for p in start]
        size = max(1, int(np.ceil(self.bootstrap * len(obs))))
        boot = torch.from_numpy(rng.integers(0, len(obs), size=(self.n_members, size)))
        obs_t, act_t = torch.from_numpy(obs.astype(np.int64)), torch.from_numpy(actions.astype(np.int64))
        moves_t, ends_t = torch.from_numpy(moves), torch.from_numpy(ends.astype(np.float32))
        optimiser = torch.optim.Adam(params, lr=self.lr)
        members = torch.arange(self.n_members)[:, None]
        for _ in range(self.steps):
            pick = boot[members, torch.randint(size, (self.n_members, self.batch_size), generator=gen)]
            logits = self._forward(params, obs_t[pick], act_t[pick])  # (E, B, 3F + 1)
            move_logits = logits[..., :-1].reshape(*pick.shape, len(self.nvec), N_MOVES)
            nll = torch.nn.functional.cross_entropy(
                move_logits.reshape(-1, N_MOVES), moves_t[pick].reshape(-1), reduction="sum"
            ) + torch.nn.functional.binary_cross_entropy_with_logits(
                logits[..., -1], ends_t[pick], reduction="sum"
            )
            optimiser.zero_grad()
            (nll / self.batch_size).backward()
            optimiser.step()
        self.params_ = [p.detach() for p in params]
        if path is not None:
            save_atomically(self.params_, path)
        return self

    def _forward(self, params: list[torch.Tensor], obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """obs (E, N, F) or (N, F) long, actions (E, N) or (N,) -> logits (E, N, 3F + 1)."""
        half = len(params) // 2
        weights, biases = params[:half], params[half:]
        first = weights[0]
        columns = [obs]
        for group in self.joint:
            flat = torch.zeros_like(obs[..., 0])
            for f in group:
                flat = flat * int(self.nvec[f]) + obs[..., f]
            columns.append(flat[..., None])
        index = torch.cat([*columns, actions[..., None]], dim=-1) + self._offsets
        if index.dim() == 2:
            x = first[:, index].sum(dim=2)
        else:
            x = first[torch.arange(len(first))[:, None, None], index].sum(dim=2)
        x = x + biases[0]
        for w, b in zip(weights[1:], biases[1:]):
            x = torch.baddbmm(b, torch.relu(x), w)
        return x

    def predict(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """obs (N, F), actions (N,) -> move probabilities (E, N, F, 3) and end probabilities (E, N)."""
        with torch.no_grad():
            obs_t = torch.as_tensor(np.asarray(obs, np.int64))
            logits = self._forward(self.params_, obs_t, torch.as_tensor(np.asarray(actions, np.int64)))
            moves = torch.softmax(logits[..., :-1].reshape(*logits.shape[:2], len(self.nvec), N_MOVES), -1)
            return moves.numpy(), torch.sigmoid(logits[..., -1]).numpy()

    def disagreement(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """(N,) max pairwise summed L1 distance of the members' predictions (class docstring)."""
        return self.disagreement_of(*self.predict(obs, actions))

    @staticmethod
    def disagreement_of(moves: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """``disagreement`` from predictions (E, N, F, 3) and (E, N)."""
        both = np.concatenate([moves.reshape(*moves.shape[:2], -1), ends[..., None], 1.0 - ends[..., None]], -1)
        return max_pairwise(both, reduce_axis=-1)

    def sample(
        self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """A draw of next obs (N, F) and ends (N,) bool from the member mean ``T_hat``."""
        moves, ends = self.predict(obs, actions)
        p = moves.mean(axis=0)  # (N, F, 3)
        move = inverse_cdf(p, rng.random(p.shape[:2]))
        next_obs = (np.asarray(obs) + move - 1) % self.nvec
        return next_obs, rng.random(len(obs)) < ends.mean(axis=0)

    def accuracy(self, data: Trajectories) -> dict[str, float]:
        """Held-out accuracy of ``T_hat``'s most likely prediction over every decision of ``data``.

        ``next_obs``: fraction of transitions whose most likely next observation
        is the true one; ``end``: fraction whose end flag (p > 0.5) is right.
        """
        obs, actions, next_obs, ends = transitions_of(data)
        moves, end_p = self.predict(obs, actions)
        predicted = (obs + moves.mean(axis=0).argmax(axis=-1) - 1) % self.nvec
        return {
            "next_obs": float((predicted == next_obs).all(axis=1).mean()),
            "end": float(((end_p.mean(axis=0) > 0.5) == ends).mean()),
            "transitions": len(obs),
        }
