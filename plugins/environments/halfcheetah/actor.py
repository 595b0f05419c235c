"""The behaviour policies' actor in numpy: SAC's tanh-squashed Gaussian MLP, stored as ``.npz``.

An ``.npz`` holds ``hidden_{i}_kernel`` ``(in, out)`` and ``hidden_{i}_bias`` ``(out,)`` for each
ReLU layer, then the two linear heads ``mean_*`` and ``log_std_*`` (``(hidden, act_dim)``). The
observation goes in unnormalised (SAC here trains on raw observations) and the squashed sample is
the action, since HalfCheetah's actions already lie in [-1, 1]. Building a dataset therefore needs
only numpy: neither stable-baselines3 nor JAX.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

GYM_ID = "HalfCheetah-v5"
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # the clip SAC's actor applies to its log-std head


@dataclass(frozen=True)
class SquashedGaussianActor:
    """``a = tanh(mean(obs) + std(obs)·ξ)``, ``ξ ~ N(0, I)``; ``tanh(mean(obs))`` when deterministic.

    Attributes:
        hidden: ``((kernel (in, out), bias (out,)), ...)`` of the ReLU layers, float32.
        mean: ``(kernel (h, A), bias (A,))`` of the pre-tanh mean head.
        log_std: ``(kernel (h, A), bias (A,))`` of the log-std head (clipped to [-20, 2]).
    """

    hidden: tuple[tuple[np.ndarray, np.ndarray], ...]
    mean: tuple[np.ndarray, np.ndarray]
    log_std: tuple[np.ndarray, np.ndarray]

    def gaussian(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """obs ``(N, obs_dim)`` -> pre-tanh mean and log-std, each ``(N, A)`` float32."""
        x = np.asarray(obs, dtype=np.float32)
        for kernel, bias in self.hidden:
            x = np.maximum(x @ kernel + bias, 0.0)
        mean = x @ self.mean[0] + self.mean[1]
        log_std = np.clip(x @ self.log_std[0] + self.log_std[1], LOG_STD_MIN, LOG_STD_MAX)
        return mean, log_std

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """obs ``(N, obs_dim)`` -> actions ``(N, A)`` float32 in [-1, 1]; a sample drawn with ``rng``,
        or the deterministic ``tanh(mean)`` when ``rng`` is ``None``."""
        mean, log_std = self.gaussian(obs)
        if rng is None:
            return np.tanh(mean)
        noise = rng.standard_normal(mean.shape).astype(np.float32)
        return np.tanh(mean + np.exp(log_std) * noise)

    def save(self, path: Path) -> None:
        """Write the weights to ``path`` (an ``.npz``)."""
        arrays = {}
        for i, (kernel, bias) in enumerate(self.hidden):
            arrays[f"hidden_{i}_kernel"], arrays[f"hidden_{i}_bias"] = kernel, bias
        arrays["mean_kernel"], arrays["mean_bias"] = self.mean
        arrays["log_std_kernel"], arrays["log_std_bias"] = self.log_std
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: Path) -> SquashedGaussianActor:
        """Read an actor written by :meth:`save`."""
        with np.load(path) as f:
            n_hidden = sum(1 for key in f.files if key.startswith("hidden_") and key.endswith("_kernel"))
            return cls(
                hidden=tuple((f[f"hidden_{i}_kernel"], f[f"hidden_{i}_bias"]) for i in range(n_hidden)),
                mean=(f["mean_kernel"], f["mean_bias"]),
                log_std=(f["log_std_kernel"], f["log_std_bias"]),
            )


def policy_record(path: Path) -> dict:
    """The JSON written beside a policy's ``.npz`` (training steps, measured returns)."""
    return json.loads(Path(path).with_suffix(".json").read_text())


def episode_returns(actor: SquashedGaussianActor, episodes: int, seed: int, stochastic: bool) -> np.ndarray:
    """True returns ``(episodes,)`` of ``actor`` over full 1000-step ``HalfCheetah-v5`` episodes.

    Environment ``i`` is reset with seed ``seed + i``; stochastic actions draw their noise from
    ``default_rng(seed)``, so the result is a function of the weights and ``seed``.
    """
    envs = [gym.make(GYM_ID) for _ in range(episodes)]
    obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(envs)])
    rng = np.random.default_rng(seed) if stochastic else None
    returns = np.zeros(episodes)
    done = np.zeros(episodes, bool)
    while not done.all():
        actions = actor.act(obs, rng)
        for i, env in enumerate(envs):
            if not done[i]:
                obs[i], reward, terminated, truncated, _ = env.step(actions[i])
                returns[i] += reward
                done[i] = terminated or truncated
    for env in envs:
        env.close()
    return returns
