"""Rollouts of a policy: one padded loop for learned models and true environments alike."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

from pbrl_bench.api.environment import BatchStep
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import Trajectories

Start = Callable[[int, np.random.Generator], np.ndarray]
"""(n, rng) -> (n, *obs_shape) start observations."""
Step = Callable[[np.ndarray, np.ndarray, np.ndarray, np.random.Generator], tuple[np.ndarray, np.ndarray]]
"""(obs (n, *obs_shape), actions (n, *act_shape), alive (n,) bool, rng) -> (next obs, ended (n,) bool).

Rows that are not ``alive`` may be stepped or skipped; their results are discarded."""


def rollout(start: Start, step: Step, policy: Policy, n: int, horizon: int, rng: np.random.Generator,
            source: str) -> Trajectories:
    """``n`` episodes of at most ``horizon`` decisions, all side by side.

    The policy acts once per decision on the running episodes; an episode stops
    when ``step`` reports it ended. Past its length an episode's observations
    repeat its last one and its actions its last action (``Trajectories``' padding).
    """
    first = np.asarray(start(n, rng))
    obs = np.repeat(first[:, None], horizon + 1, axis=1)
    actions: np.ndarray | None = None
    lengths = np.full(n, horizon)
    alive = np.ones(n, bool)
    for t in range(horizon):
        running = np.flatnonzero(alive)
        chosen = np.asarray(policy.act(obs[running, t], t, rng))
        if actions is None:
            actions = np.zeros((n, horizon, *chosen.shape[1:]), chosen.dtype)
        actions[running, t] = chosen
        nxt, ended = step(obs[:, t], actions[:, t], alive, rng)
        obs[:, t + 1] = np.where(alive.reshape(-1, *[1] * (obs.ndim - 2)), nxt, obs[:, t])
        stop = alive & np.asarray(ended, bool)
        lengths[stop] = t + 1
        alive &= ~stop
        if not alive.any():
            obs[:, t + 2 :] = obs[:, t + 1 : t + 2]
            break
    assert actions is not None, "horizon must be at least 1"
    for i in np.flatnonzero(lengths < horizon):
        actions[i, lengths[i] :] = actions[i, lengths[i] - 1]
    return Trajectories(obs, actions, lengths, source)


def rollout_gym(envs: Sequence[gym.Env], policy: Policy, n: int, horizon: int,
                rng: np.random.Generator, vector_step: BatchStep | None = None) -> Trajectories:
    """``n`` episodes in true gymnasium environments, ``len(envs)`` at a time side by side
    (source ``"rollout"``); each ``reset`` seed is drawn from ``rng``. With ``vector_step``
    the envs only reset, and it steps a batch's episodes at once (the same episodes)."""
    batches = []
    for begin in range(0, n, len(envs)):
        batch = list(envs[: min(len(envs), n - begin)])

        def start(k: int, rng: np.random.Generator, batch: list[gym.Env] = batch) -> np.ndarray:
            return np.stack([np.asarray(env.reset(seed=int(rng.integers(2**31)))[0]) for env in batch])

        def step(obs: np.ndarray, actions: np.ndarray, alive: np.ndarray, rng: np.random.Generator,
                 batch: list[gym.Env] = batch) -> tuple[np.ndarray, np.ndarray]:
            if vector_step is not None:
                return vector_step(obs, actions)
            nxt, ended = obs.copy(), np.zeros(len(batch), bool)
            for i in np.flatnonzero(alive):
                step_obs, _, terminated, truncated, _ = batch[i].step(actions[i])
                nxt[i], ended[i] = step_obs, terminated or truncated
            return nxt, ended

        batches.append(rollout(start, step, policy, len(batch), horizon, rng, "rollout"))
    return Trajectories.concatenate(batches)
