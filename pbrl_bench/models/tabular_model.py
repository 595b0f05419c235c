"""The learned tabular model strategies simulate in and learners plan in."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pbrl_bench.models.reward import RewardEnsemble
from pbrl_bench.models.transition import TabularTransitionEnsemble
from pbrl_bench.objective import Objective
from pbrl_bench.policy import Policy
from pbrl_bench.tabular import TabularMDP
from pbrl_bench.trajectories import Trajectories

Featurizer = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class TabularModel:
    """``T_hat`` (member mean), ``u_T`` and the reward-feature tables of an enumerable env.

    u_T: (S, A) = ``r_max`` × max pairwise L1 distance of the members' P(· | s, a).
    Features are tabulated once: (S, A, F) for ``"state-action"`` features or
    (S, F) for ``"next-state"`` features, whose rewards are then taken in
    expectation under ``T_hat``.
    """

    def __init__(
        self,
        ensemble: TabularTransitionEnsemble,
        horizon: int,
        r_max: float,
        featurize: Featurizer,
        feature_of: str,
    ):
        self.ensemble, self.horizon, self.r_max = ensemble, horizon, r_max
        self.feature_of = feature_of
        S, A = ensemble.n_states, ensemble.n_actions
        states = np.arange(S)
        if feature_of == "next-state":
            self.feature_table = featurize(states, np.zeros(S, int), states)
        else:
            s, a = np.meshgrid(states, np.arange(A), indexing="ij")
            self.feature_table = featurize(s, a, s)

    @property
    def P(self) -> np.ndarray:
        return self.ensemble.mean_

    @property
    def u_T(self) -> np.ndarray:
        return self.r_max * self.ensemble.disagreement_

    @property
    def n_states(self) -> int:
        return self.ensemble.n_states

    @property
    def n_actions(self) -> int:
        return self.ensemble.n_actions

    def member_rewards(self, rewards: RewardEnsemble) -> np.ndarray:
        """(E, S, A) each reward member's expected step reward under ``T_hat``."""
        table = rewards.step_rewards(self.feature_table)
        if self.feature_of == "next-state":
            return np.einsum("sat,et->esa", self.P, table)
        return table

    def reward_uncertainty(self, rewards: RewardEnsemble) -> np.ndarray:
        """u_R: (S, A) max pairwise |R_i − R_j| (next-state features: its expectation)."""
        u = RewardEnsemble.reward_uncertainty(rewards.step_rewards(self.feature_table))
        return self.P @ u if self.feature_of == "next-state" else u

    def objective(
        self,
        rewards: RewardEnsemble | None = None,
        member: int | None = None,
        lambda_R: float = 0.0,
        transition_coef: float = 0.0,
        base: np.ndarray | None = None,
    ) -> Objective:
        """``R + transition_coef·u_T − lambda_R·u_R`` as an (S, A) table.

        R is member ``member`` of ``rewards``, their mean when ``member`` is
        None, or the given ``base`` (S, A) table (reference rows).
        """
        if base is not None:
            table = np.array(base, dtype=float)
        else:
            members = self.member_rewards(rewards)
            table = members.mean(axis=0) if member is None else members[member]
        if lambda_R:
            table = table - lambda_R * self.reward_uncertainty(rewards)
        if transition_coef:
            table = table + transition_coef * self.u_T
        return Objective(table=table)

    def as_mdp(self, objective: Objective) -> TabularMDP:
        """The learned MDP paying ``objective.table``."""
        return TabularMDP(
            self.P, objective.table, self.ensemble.init_, self.horizon, self.ensemble.terminal_
        )

    def simulate(self, policy: Policy, n: int, rng: np.random.Generator) -> Trajectories:
        """``n`` rollouts of ``policy`` in ``T_hat`` (source ``"simulated"``)."""
        return sample_rollouts(
            self.P, self.ensemble.init_, self.ensemble.terminal_, self.horizon, policy, n, rng,
            source="simulated",
        )


def sample_rollouts(
    P: np.ndarray,
    init: np.ndarray,
    terminal: np.ndarray,
    horizon: int,
    policy: Policy,
    n: int,
    rng: np.random.Generator,
    source: str,
) -> Trajectories:
    """Vectorised rollouts in a tabular model P (S, A, S); episodes stop on terminal states."""
    S = len(init)
    obs = np.zeros((n, horizon + 1), np.int64)
    actions = np.zeros((n, horizon), np.int64)
    lengths = np.full(n, horizon)
    alive = np.ones(n, bool)
    obs[:, 0] = _sample(np.broadcast_to(init, (n, S)), rng)
    for t in range(horizon):
        a = policy.act(obs[:, t], t, rng)
        actions[:, t] = a
        nxt = _sample(P[obs[:, t], a], rng)
        obs[:, t + 1] = np.where(alive, nxt, obs[:, t])
        ended = alive & terminal[obs[:, t + 1]]
        lengths[ended] = t + 1
        alive &= ~ended
        if not alive.any():
            obs[:, t + 2 :] = obs[:, t + 1 : t + 2]
            break
    return Trajectories(obs, actions, lengths, source)


def _sample(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Inverse-CDF sampling of one index per row of ``probs`` (N, K)."""
    u = rng.random(len(probs))[:, None]
    return np.minimum((np.cumsum(probs, axis=1) < u).sum(axis=1), probs.shape[1] - 1)
