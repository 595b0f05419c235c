"""Ground-truth evaluation: true rewards and returns of trajectories, policy values and the 0–100 score."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.policy import Policy, TabularPolicy, UniformRandomPolicy
from pbrl_bench.api.references import ReferenceValues
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.mdp.rollout import rollout_gym
from pbrl_bench.mdp.tabular import optimal_policy_of, policy_value


@dataclass(frozen=True)
class Evaluation:
    """value: expected true return; stderr: its Monte-Carlo standard error (0 when exact)."""

    value: float
    stderr: float = 0.0


REFERENCE_SEED = 20250101
"""Seed of the Monte-Carlo reference values (the same in every trial)."""
PARALLEL_EPISODES = 100
"""Episodes run side by side in a Monte-Carlo evaluation."""


def true_step_rewards(env: Environment, trajectories: Trajectories) -> np.ndarray:
    """(N, H) true reward of each decision taken, 0 past ``lengths``."""
    obs = trajectories.observations
    step_args = (obs[:, :-1], trajectories.actions, obs[:, 1:])
    if env.time_dependent_reward:
        t = np.broadcast_to(np.arange(trajectories.horizon), trajectories.mask.shape)
        steps = env.reward(*step_args, t=t)
    else:
        steps = env.reward(*step_args)
    return steps * trajectories.mask


def true_returns(env: Environment, trajectories: Trajectories) -> np.ndarray:
    """(N,) sum of the true step rewards over the decisions taken."""
    return true_step_rewards(env, trajectories).sum(axis=1)


def optimal_policy(env: Environment) -> Policy:
    """``pi-star``: exact DP in the true tabular MDP with the true reward, else the env's own."""
    mdp = env.tabular_mdp()
    if mdp is None:
        policy = env.optimal_policy()
        if policy is None:
            raise NotImplementedError(f"{env.name} has neither an exact model nor an optimal_policy()")
        return policy
    return optimal_policy_of(mdp)


def reference_values(env: Environment) -> ReferenceValues:
    """Values of the uniform and the optimal policy: the environment's declared ones
    (``env.reference_returns()``, e.g. D4RL's), else exact for tabular envs, else Monte-Carlo
    over ``env.evaluation_episodes`` with ``REFERENCE_SEED``."""
    declared = env.reference_returns()
    if declared is not None:
        return declared
    mdp = env.tabular_mdp()
    if mdp is None:
        rng = np.random.default_rng(REFERENCE_SEED)
        optimal = evaluate(env, optimal_policy(env), rng)
        return ReferenceValues(random=evaluate(env, random_policy(env), rng).value, optimal=optimal.value)
    uniform = TabularPolicy.uniform(mdp.horizon, mdp.n_states, mdp.n_actions)
    best = optimal_policy(env)
    assert isinstance(best, TabularPolicy)
    return ReferenceValues(random=policy_value(mdp, uniform.probs), optimal=policy_value(mdp, best.probs))


def evaluate(
    env: Environment, policy: Policy, rng: np.random.Generator, episodes: int | None = None
) -> Evaluation:
    """True value of ``policy``: exact for tabular envs, else a Monte-Carlo mean over
    ``episodes`` (default ``env.evaluation_episodes``) with its standard error."""
    mdp = env.tabular_mdp()
    if mdp is not None and isinstance(policy, TabularPolicy):
        return Evaluation(policy_value(mdp, policy.probs))
    episodes = episodes or env.evaluation_episodes
    envs = [env.make_for_models() for _ in range(min(PARALLEL_EPISODES, episodes))]
    try:
        returns = true_returns(env, rollout_gym(envs, policy, episodes, env.horizon, rng, env.vector_step()))
    finally:
        for gym_env in envs:
            gym_env.close()
    return Evaluation(float(returns.mean()), float(returns.std(ddof=1) / np.sqrt(len(returns))))


def random_policy(env: Environment) -> Policy:
    """The uniform policy of ``env``'s action space."""
    mdp = env.tabular_mdp()
    if mdp is not None:
        return TabularPolicy.uniform(mdp.horizon, mdp.n_states, mdp.n_actions)
    return UniformRandomPolicy(env.action_space)
