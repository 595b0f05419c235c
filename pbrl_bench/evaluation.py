"""Ground-truth evaluation and the 0–100 score."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbrl_bench.environment import Environment
from pbrl_bench.oracle import true_returns
from pbrl_bench.policy import Policy, TabularPolicy, UniformRandomPolicy
from pbrl_bench.rollout import rollout_env
from pbrl_bench.tabular import backward_induction, greedy_probs, policy_value


@dataclass(frozen=True)
class Evaluation:
    """value: expected true return; stderr: its Monte-Carlo standard error (0 when exact)."""

    value: float
    stderr: float = 0.0


@dataclass(frozen=True)
class ReferenceValues:
    """True values of the uniform policy (score 0) and of the optimal policy (score 100)."""

    random: float
    optimal: float

    def score(self, value: float) -> float:
        """``100 · (V − V_random) / (V* − V_random)``."""
        return 100.0 * (value - self.random) / (self.optimal - self.random)


def optimal_policy(env: Environment) -> TabularPolicy:
    """``pi-star``: exact DP in the true tabular MDP with the true reward."""
    mdp = env.tabular_mdp()
    actions, _ = backward_induction(mdp.P, mdp.expected_reward(), mdp.horizon, mdp.terminal)
    return TabularPolicy(greedy_probs(actions, mdp.n_actions))


def reference_values(env: Environment) -> ReferenceValues:
    """Exact reference values of a tabular environment."""
    mdp = env.tabular_mdp()
    if mdp is None:
        raise NotImplementedError(f"{env.name} has no exact model; give it reference values")
    uniform = TabularPolicy.uniform(mdp.horizon, mdp.n_states, mdp.n_actions)
    return ReferenceValues(
        random=policy_value(mdp, uniform.probs), optimal=policy_value(mdp, optimal_policy(env).probs)
    )


def evaluate(
    env: Environment, policy: Policy, rng: np.random.Generator, episodes: int = 1000
) -> Evaluation:
    """True value of ``policy``: exact for tabular envs, else a Monte-Carlo mean over ``episodes``."""
    mdp = env.tabular_mdp()
    if mdp is not None and isinstance(policy, TabularPolicy):
        return Evaluation(policy_value(mdp, policy.probs))
    gym_env = env.make()
    try:
        returns = true_returns(env, rollout_env(gym_env, policy, episodes, env.horizon, rng))
    finally:
        gym_env.close()
    return Evaluation(float(returns.mean()), float(returns.std(ddof=1) / np.sqrt(len(returns))))


def random_policy(env: Environment) -> Policy:
    """The uniform policy of ``env``'s action space."""
    mdp = env.tabular_mdp()
    if mdp is not None:
        return TabularPolicy.uniform(mdp.horizon, mdp.n_states, mdp.n_actions)
    return UniformRandomPolicy(env.action_space)
