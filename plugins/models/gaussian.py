"""An ensemble of Gaussian MLPs of the change in a continuous observation (HalfCheetah)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional

from pbrl_bench import EnsembleMLP, Trajectories, fit_key, load_cached, save_atomically

MAX_LOG_STD, MIN_LOG_STD = 0.5, -10.0
"""Soft bounds of a member's log standard deviation, in normalised units (as PETS and MOPO)."""
PAPER_HIDDEN = (512, 256, 128, 64, 32)


def box_transitions(data: Trajectories) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """obs (M, D), actions (M, A) and next obs (M, D) float32 of every decision taken."""
    mask = data.mask
    return (data.observations[:, :-1][mask].astype(np.float32), data.actions[mask].astype(np.float32),
            data.observations[:, 1:][mask].astype(np.float32))


class GaussianTransitionEnsemble:
    """``E`` Gaussian MLPs ``(obs, action) -> N(obs' − obs; μ_i, diag σ_i²)``, each fit on a bootstrap.

    Inputs ``obs ⊕ action`` and targets ``obs' − obs`` are standardised by the data's mean and
    std (the normaliser is kept across refits). A member is an MLP with ReLU and ``hidden``
    layers whose ``2D`` outputs are the normalised mean and log-std (log-std softly bounded to
    [``MIN_LOG_STD``, ``MAX_LOG_STD``]). Training: minibatch Adam (``steps`` × ``batch_size``
    per member, drawn from the member's own bootstrap of ⌈``bootstrap``·M⌉ indices with
    replacement) on the Gaussian negative log-likelihood.

    disagreement: the max pairwise distance of the members' means, as the root mean square of
    their difference over the ``D`` dimensions in units of the data's delta std.

    Fitted attributes: ``params_`` (the MLP's weights, then biases), ``norm_`` (input mean,
    input std, target mean, target std: (D+A,), (D+A,), (D,), (D,)).
    """

    def __init__(self, n_members: int = 5, hidden: Sequence[int] = PAPER_HIDDEN, steps: int = 5000,
                 batch_size: int = 256, lr: float = 1e-3, bootstrap: float = 0.9, seed: int = 0):
        self.n_members, self.hidden = n_members, tuple(int(h) for h in hidden)
        self.steps, self.batch_size, self.lr = steps, batch_size, lr
        self.bootstrap, self.seed = bootstrap, seed

    @property
    def hyperparameters(self) -> dict:
        """Everything besides the data that determines a fit (cache keys)."""
        return {"n_members": self.n_members, "hidden": self.hidden, "steps": self.steps,
                "batch_size": self.batch_size, "lr": self.lr, "bootstrap": self.bootstrap, "seed": self.seed,
                "target": "delta", "log_std": (MIN_LOG_STD, MAX_LOG_STD)}

    def fit(self, data: Trajectories, warm_start: GaussianTransitionEnsemble | None = None,
            cache_dir: Path | None = None) -> GaussianTransitionEnsemble:
        """Fit on every decision of ``data`` (N, H+1, D); continue from ``warm_start``'s parameters
        and normaliser when given (never cached then)."""
        obs, actions, next_obs = box_transitions(data)
        inputs, targets = np.concatenate([obs, actions], axis=1), next_obs - obs
        path = None
        if cache_dir is not None and warm_start is None:
            path = Path(cache_dir) / f"{fit_key('gaussian-transitions', self.hyperparameters, data)}.pt"
            cached = load_cached(path)
            if cached is not None:
                self.params_, self.norm_ = cached[:-4], cached[-4:]
                return self
        rng = np.random.default_rng(self.seed)
        gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
        if warm_start is not None:
            self.norm_, start = warm_start.norm_, warm_start.params_
        else:
            self.norm_ = [torch.from_numpy(x) for x in (inputs.mean(0), inputs.std(0) + 1e-6,
                                                        targets.mean(0), targets.std(0) + 1e-6)]
            net = EnsembleMLP(self.n_members, inputs.shape[1], 2 * targets.shape[1], self.hidden, gen)
            start = [*net.weights, *net.biases]
        params = [p.detach().clone().requires_grad_() for p in start]
        x = (torch.from_numpy(inputs) - self.norm_[0]) / self.norm_[1]
        y = (torch.from_numpy(targets) - self.norm_[2]) / self.norm_[3]
        size = max(1, int(np.ceil(self.bootstrap * len(x))))
        boot = torch.from_numpy(rng.integers(0, len(x), size=(self.n_members, size)))
        members = torch.arange(self.n_members)[:, None]
        optimiser = torch.optim.Adam(params, lr=self.lr)
        for _ in range(self.steps):
            pick = boot[members, torch.randint(size, (self.n_members, self.batch_size), generator=gen)]
            mean, log_std = self._forward(params, x[pick])
            nll = 0.5 * ((y[pick] - mean) ** 2 * torch.exp(-2 * log_std)) + log_std
            optimiser.zero_grad()
            nll.mean().backward()
            optimiser.step()
        self.params_ = [p.detach() for p in params]
        if path is not None:
            save_atomically([*self.params_, *self.norm_], path)
        return self

    @staticmethod
    def _forward(params: list[torch.Tensor], x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised inputs (E, N, D+A) or (N, D+A) -> normalised mean and log-std, each (E, N, D)."""
        half = len(params) // 2
        weights, biases = params[:half], params[half:]
        if x.dim() == 2:
            x = x.unsqueeze(0).expand(len(weights[0]), -1, -1)
        for i, (w, b) in enumerate(zip(weights, biases)):
            x = torch.baddbmm(b, x, w)
            if i < half - 1:
                x = torch.relu(x)
        mean, raw = x.chunk(2, dim=-1)
        log_std = MAX_LOG_STD - functional.softplus(MAX_LOG_STD - raw)
        return mean, MIN_LOG_STD + functional.softplus(log_std - MIN_LOG_STD)

    def predict_normalised(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """obs (N, D), actions (N, A) -> each member's delta mean and log-std (E, N, D), normalised."""
        x = torch.from_numpy(np.concatenate([np.asarray(obs, np.float32), np.asarray(actions, np.float32)], 1))
        with torch.no_grad():
            mean, log_std = self._forward(self.params_, (x - self.norm_[0]) / self.norm_[1])
        return mean.numpy(), log_std.numpy()

    def predict(self, obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """obs (N, D), actions (N, A) -> each member's next-obs mean and std (E, N, D), in obs units."""
        mean, log_std = self.predict_normalised(obs, actions)
        scale, shift = self.norm_[3].numpy(), self.norm_[2].numpy()
        return np.asarray(obs, np.float32) + mean * scale + shift, np.exp(log_std) * scale

    def disagreement(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """(N,) max pairwise RMS distance of the members' normalised means (class docstring)."""
        mean, _ = self.predict_normalised(obs, actions)
        return self.disagreement_of(mean)

    @staticmethod
    def disagreement_of(normalised_mean: np.ndarray) -> np.ndarray:
        """``disagreement`` from the members' normalised means (E, N, D)."""
        best = np.zeros(normalised_mean.shape[1], np.float32)
        for i in range(len(normalised_mean)):
            for j in range(i + 1, len(normalised_mean)):
                gap = np.sqrt(np.mean((normalised_mean[i] - normalised_mean[j]) ** 2, axis=-1))
                best = np.maximum(best, gap)
        return best

    def sample(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A draw of next obs (N, D) from ``T_hat``, the uniform mixture of the members: each row
        picks a member, then a Gaussian draw of it."""
        mean, std = self.predict(obs, actions)
        member = rng.integers(len(mean), size=len(obs))
        rows = np.arange(len(obs))
        return mean[member, rows] + std[member, rows] * rng.standard_normal(mean.shape[1:])
