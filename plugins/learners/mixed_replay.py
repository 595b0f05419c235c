"""MOPO's replay batches: a fixed share of each SAC batch drawn from the data's own transitions."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from pbrl_bench import BoxModel, Objective


class MixedReplayBuffer(ReplayBuffer):
    """SB3's ``ReplayBuffer`` of model rollouts, whose ``sample`` replaces ``real_ratio`` of each batch
    by draws from ``real``: the data's transitions paid by the current objective (set with
    :meth:`use`; HalfCheetah's data never terminates, so their ``dones`` are 0)."""

    def __init__(self, *args: Any, real_ratio: float = 0.05, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.real_ratio = real_ratio
        self.real: tuple[torch.Tensor, ...] | None = None
        self._draws = np.random.default_rng(0)

    def use(self, model: BoxModel, objective: Objective, n: int, rng: np.random.Generator) -> None:
        """Draw ``n`` data transitions from ``model`` and pay each ``objective.fn`` (decision index 0)."""
        assert objective.fn is not None
        obs, actions, nxt = model.data_transitions(n, rng)
        reward = np.asarray(objective.fn(obs, actions, nxt, np.zeros(n, np.int64)), np.float32)
        self.real = tuple(torch.as_tensor(np.asarray(x, np.float32), device=self.device)
                          for x in (obs, actions, nxt, reward[:, None]))
        self._draws = np.random.default_rng(rng.integers(2**31))

    def sample(self, batch_size: int, env: Any = None) -> ReplayBufferSamples:
        n_real = 0 if self.real is None else int(round(self.real_ratio * batch_size))
        model = super().sample(batch_size - n_real, env)
        if n_real == 0:
            return model
        assert self.real is not None
        rows = torch.as_tensor(self._draws.integers(len(self.real[0]), size=n_real))
        obs, actions, nxt, reward = (x[rows] for x in self.real)
        return ReplayBufferSamples(
            observations=torch.cat([model.observations, obs]),
            actions=torch.cat([model.actions, actions]),
            next_observations=torch.cat([model.next_observations, nxt]),
            dones=torch.cat([model.dones, torch.zeros_like(reward)]),
            rewards=torch.cat([model.rewards, reward]),
        )
