"""Rollouts of a policy in a true gymnasium environment."""

from __future__ import annotations

import numpy as np

from pbrl_bench.policy import Policy
from pbrl_bench.trajectories import Trajectories


def rollout_env(env, policy: Policy, n: int, horizon: int, rng: np.random.Generator) -> Trajectories:
    """``n`` episodes of at most ``horizon`` decisions; seeds of ``env.reset`` come from ``rng``."""
    observations, actions, lengths = [], [], []
    for _ in range(n):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        ep_obs, ep_act = [obs], []
        for t in range(horizon):
            action = policy.act(np.asarray([obs]), t, rng)[0]
            obs, _, terminated, truncated, _ = env.step(action)
            ep_obs.append(obs)
            ep_act.append(action)
            if terminated or truncated:
                break
        length = len(ep_act)
        pad = horizon - length
        ep_obs += [ep_obs[-1]] * pad
        ep_act += [ep_act[-1]] * pad
        observations.append(np.asarray(ep_obs))
        actions.append(np.asarray(ep_act))
        lengths.append(length)
    return Trajectories(np.stack(observations), np.stack(actions), np.asarray(lengths), "rollout")


def rollout_lockstep(envs: list, policy: Policy, n: int, horizon: int, rng: np.random.Generator) -> Trajectories:
    """``n`` episodes, ``len(envs)`` at a time side by side, one ``policy.act`` call per decision
    for all running episodes (cheap batched policies); seeds of ``reset`` come from ``rng``."""
    observations, actions, lengths = [], [], []
    for start in range(0, n, len(envs)):
        batch = envs[: min(len(envs), n - start)]
        first = [env.reset(seed=int(rng.integers(2**31)))[0] for env in batch]
        obs = np.zeros((len(batch), horizon + 1, *np.shape(first[0])), np.asarray(first[0]).dtype)
        obs[:, 0] = first
        acts = None
        length = np.full(len(batch), horizon)
        alive = np.ones(len(batch), bool)
        for t in range(horizon):
            running = np.flatnonzero(alive)
            chosen = np.asarray(policy.act(obs[running, t], t, rng))
            if acts is None:
                acts = np.zeros((len(batch), horizon, *chosen.shape[1:]), chosen.dtype)
            acts[running, t] = chosen
            obs[:, t + 1] = obs[:, t]
            for i, action in zip(running, chosen):
                step_obs, _, terminated, truncated, _ = batch[i].step(action)
                obs[i, t + 1] = step_obs
                if terminated or truncated:
                    length[i], alive[i] = t + 1, False
            if not alive.any():
                obs[:, t + 2 :] = obs[:, t + 1 : t + 2]
                break
        observations.append(obs)
        actions.append(acts)
        lengths.append(length)
    return Trajectories(np.concatenate(observations), np.concatenate(actions), np.concatenate(lengths), "rollout")
