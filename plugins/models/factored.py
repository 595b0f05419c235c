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
    load_cached,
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
    member's *move network* predicts, from one-hot(factors) ⊕ one-hot(action)
    through an MLP (``hidden`` × 2, ReLU), a categorical over the move {−1, 0, +1}
    of every factor (``F`` heads of 3). Factors are predicted independently given
    (s, a). ``joint`` groups of factors (e.g. ``((0, 1),)``: the agent's cell) add
    the one-hot of their joint value to the input, so the MLP can tell apart what
    is particular to a combination (a wall cell) without learning an interaction.

    Whether the episode ends is a property of the state entered, as for the
    tabular models' terminal states: a member's *end network* (the same MLP shape)
    maps the next observation, one-hot(factors) ⊕ joint groups ⊕ the one-hot of
    each ``relative`` pair's difference ``(f_i − f_j) mod nvec[i]`` (e.g.
    ``((0, 3), (1, 4))``: the agent's offset from the goal), to the Bernoulli
    "the episode ends on entering it". A step's end probability is that of the
    next observation the member predicts (its most likely one in ``predict``; the
    sampled one in ``sample``). Training is minibatch Adam (``steps`` ×
    ``batch_size`` per member) on the data's true next observations; the first
    layer of a one-hot input is a sum of weight rows, so inputs are never built.

    u_T (``disagreement``): max pairwise over members of the summed L1 distances
    of the factors' move distributions plus the L1 distance of the end
    Bernoullis (an upper bound on the L1 distance of the joint distributions).

    Fitted attributes: ``params_`` (trained tensors: the move network's, then the
    end network's), ``init_`` (N0, F) start observations of the data.
    """

    def __init__(
        self,
        nvec: Sequence[int],
        n_actions: int,
        joint: Sequence[Sequence[int]] = (),
        relative: Sequence[Sequence[int]] = (),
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
        self.relative = tuple((int(i), int(j)) for i, j in relative)
        self.n_actions, self.n_members, self.hidden = n_actions, n_members, hidden
        self.steps, self.batch_size, self.lr = steps, batch_size, lr
        self.bootstrap, self.seed = bootstrap, seed
        joint_sizes = [int(np.prod(self.nvec[list(g)])) for g in self.joint]
        move_sizes = [*self.nvec.tolist(), *joint_sizes, n_actions]
        end_sizes = [*self.nvec.tolist(), *joint_sizes, *(int(self.nvec[i]) for i, _ in self.relative)]
        self._move_offsets = torch.from_numpy(np.concatenate([[0], np.cumsum(move_sizes)[:-1]]))
        self._end_offsets = torch.from_numpy(np.concatenate([[0], np.cumsum(end_sizes)[:-1]]))
        self._move_dims = (int(sum(move_sizes)), N_MOVES * len(self.nvec))
        self._end_dims = (int(sum(end_sizes)), 1)
        self._split = 2 * (2 + 1)  # weights and biases of the move network's three layers

    @property
    def hyperparameters(self) -> dict:
        """Everything besides the data that determines a fit (cache keys)."""
        return {
            "nvec": self.nvec.tolist(), "joint": self.joint, "relative": self.relative,
            "n_actions": self.n_actions, "n_members": self.n_members, "end": "next-state",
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
            cached = load_cached(path)
            if cached is not None:
                self.params_ = cached
                return self
        rng = np.random.default_rng(self.seed)
        gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
        hidden = (self.hidden, self.hidden)
        move_net = EnsembleMLP(self.n_members, *self._move_dims, hidden, gen)
        end_net = EnsembleMLP(self.n_members, *self._end_dims, hidden, gen)
        start = warm_start.params_ if warm_start is not None else [
            *move_net.weights, *move_net.biases, *end_net.weights, *end_net.biases]
        params = [p.detach().clone().requires_grad_() for p in start]
        size = max(1, int(np.ceil(self.bootstrap * len(obs))))
        boot = torch.from_numpy(rng.integers(0, len(obs), size=(self.n_members, size)))
        obs_t, act_t = torch.from_numpy(obs.astype(np.int64)), torch.from_numpy(actions.astype(np.int64))
        next_t = torch.from_numpy(next_obs.astype(np.int64))
        moves_t, ends_t = torch.from_numpy(moves), torch.from_numpy(ends.astype(np.float32))
        optimiser = torch.optim.Adam(params, lr=self.lr)
        members = torch.arange(self.n_members)[:, None]
        for _ in range(self.steps):
            pick = boot[members, torch.randint(size, (self.n_members, self.batch_size), generator=gen)]
            move_logits = self._move_logits(params, obs_t[pick], act_t[pick])  # (E, B, F, 3)
            end_logits = self._end_logits(params, next_t[pick])  # (E, B)
            nll = torch.nn.functional.cross_entropy(
                move_logits.reshape(-1, N_MOVES), moves_t[pick].reshape(-1), reduction="sum"
            ) + torch.nn.functional.binary_cross_entropy_with_logits(end_logits, ends_t[pick], reduction="sum")
            optimiser.zero_grad()
            (nll / self.batch_size).backward()
            optimiser.step()
        self.params_ = [p.detach() for p in params]
        if path is not None:
            save_atomically(self.params_, path)
        return self

    def _index(self, obs: torch.Tensor, columns: list[torch.Tensor], offsets: torch.Tensor) -> torch.Tensor:
        """Positions (..., K) of the ones of a one-hot input: factors, joint groups, then ``columns``."""
        parts = [obs]
        for group in self.joint:
            flat = torch.zeros_like(obs[..., 0])
            for f in group:
                flat = flat * int(self.nvec[f]) + obs[..., f]
            parts.append(flat[..., None])
        return torch.cat([*parts, *(c[..., None] for c in columns)], dim=-1) + offsets

    @staticmethod
    def _mlp(params: list[torch.Tensor], index: torch.Tensor) -> torch.Tensor:
        """An ensemble MLP (weights, then biases) on the one-hot input with ones at ``index``
        ((N, K) shared or (E, N, K) per member) -> (E, N, out)."""
        half = len(params) // 2
        weights, biases = params[:half], params[half:]
        first = weights[0]
        if not torch.is_grad_enabled():  # a bag of rows per input: 5x faster than gathering, the same sums
            members, n_in = first.shape[:2]  # one bag over the members' stacked rows: one call, not E
            rows = index + torch.arange(0, members * n_in, n_in).view(-1, 1, 1)  # (E, N, K)
            x = torch.nn.functional.embedding_bag(rows.reshape(-1, rows.shape[-1]),
                                                  first.reshape(members * n_in, -1), mode="sum")
            x = x.view(members, -1, first.shape[-1])
        elif index.dim() == 2:  # a fit keeps gathering: embedding_bag's gradient sums in another order
            x = first[:, index].sum(dim=2)
        else:
            x = first[torch.arange(len(first))[:, None, None], index].sum(dim=2)
        x = x + biases[0]
        for w, b in zip(weights[1:], biases[1:]):
            x = torch.baddbmm(b, torch.relu(x), w)
        return x

    def _move_logits(self, params: list[torch.Tensor], obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """obs (E, N, F) or (N, F) long, actions (E, N) or (N,) -> move logits (E, N, F, 3)."""
        logits = self._mlp(params[: self._split], self._index(obs, [actions], self._move_offsets))
        return logits.reshape(*logits.shape[:2], len(self.nvec), N_MOVES)

    def _end_logits(self, params: list[torch.Tensor], next_obs: torch.Tensor) -> torch.Tensor:
        """next obs (E, N, F) or (N, F) long -> end logits (E, N)."""
        offsets = [(next_obs[..., i] - next_obs[..., j]) % int(self.nvec[i]) for i, j in self.relative]
        return self._mlp(params[self._split :], self._index(next_obs, offsets, self._end_offsets))[..., 0]

    def predict(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """obs (N, F), actions (N,) -> move probabilities (E, N, F, 3) and end probabilities (E, N),
        each member's at its own most likely next observation."""
        moves = self.move_probabilities(obs, actions)
        likely = (np.asarray(obs, np.int64)[None] + moves.argmax(axis=-1) - 1) % self.nvec  # (E, N, F)
        return moves, self.end_probability(likely)

    def move_probabilities(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """obs (N, F), actions (N,) -> each member's move probabilities (E, N, F, 3)."""
        with torch.no_grad():
            obs_t = torch.as_tensor(np.asarray(obs, np.int64))
            actions_t = torch.as_tensor(np.asarray(actions, np.int64))
            return torch.softmax(self._move_logits(self.params_, obs_t, actions_t), -1).numpy()

    def end_probability(self, next_obs: np.ndarray) -> np.ndarray:
        """next obs (N, F), or (E, N, F) one per member -> (E, N) each member's probability that
        entering it ends the episode."""
        with torch.no_grad():
            return torch.sigmoid(self._end_logits(self.params_, torch.as_tensor(np.asarray(next_obs, np.int64)))
                                 ).numpy()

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
        """A draw of next obs (N, F) from the member mean ``T_hat``, and of ends (N,) bool from the
        members' mean end probability of that next observation."""
        moves = self.move_probabilities(obs, actions)
        move = inverse_cdf(moves.mean(axis=0), rng.random(moves.shape[1:3]))
        next_obs = (np.asarray(obs) + move - 1) % self.nvec
        return next_obs, rng.random(len(obs)) < self.end_probability(next_obs).mean(axis=0)

    def accuracy(self, data: Trajectories) -> dict[str, float]:
        """Held-out accuracy of ``T_hat``'s most likely prediction over every decision of ``data``.

        ``next_obs``: fraction of transitions whose most likely next observation
        is the true one; ``end``: fraction whose end flag (p > 0.5) is right;
        ``end_rate``: the mean end probability on the transitions that did end.
        """
        obs, actions, next_obs, ends = transitions_of(data)
        moves, end_p = self.predict(obs, actions)
        predicted = (obs + moves.mean(axis=0).argmax(axis=-1) - 1) % self.nvec
        mean_end = end_p.mean(axis=0)
        return {
            "next_obs": float((predicted == next_obs).all(axis=1).mean()),
            "end": float(((mean_end > 0.5) == ends).mean()),
            "end_rate": float(mean_end[ends].mean()) if ends.any() else float("nan"),
            "transitions": len(obs),
        }
