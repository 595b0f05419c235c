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
