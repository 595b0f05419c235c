"""An enumerable learned model given by its tables: the one implementation of
:class:`~pbrl_bench.EnumerableModel`'s objectives, planning MDP and rollouts."""

from __future__ import annotations

import copy

import numpy as np

from pbrl_bench.api.model import EnumerableModel, Featurizer
from pbrl_bench.api.objective import Objective, ObjectiveTerms, RewardModel, TrueReward
from pbrl_bench.api.policy import Policy, inverse_cdf
from pbrl_bench.api.tabular import TabularMDP
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.mdp.rollout import rollout
from pbrl_bench.models.objective import ObjectiveRecipe
from pbrl_bench.models.uncertainty import reward_uncertainty


class EnumerableTableModel(ObjectiveRecipe, EnumerableModel):
    """``T_hat`` given as tables, with ``u_T`` and the reward-feature tables of an enumerable env.

    P: (S, A, S) transitions; init: (S,) start distribution; terminal: (S,) bool;
    u_T_table: (S, A) transition uncertainty in reward units (zeros for an exact model);
    horizon: decisions per episode. Features are tabulated once: (S, A, F) for
    ``"state-action"`` features or (S, F) for ``"next-state"`` features, whose
    rewards are then taken in expectation under ``T_hat``.
    """

    def __init__(
        self,
        P: np.ndarray,
        init: np.ndarray,
        terminal: np.ndarray,
        u_T_table: np.ndarray,
        horizon: int,
        featurize: Featurizer,
        feature_of: str,
    ):
        self._P, self._init, self._terminal = P, init, np.asarray(terminal, bool)
        self.u_T_table, self.horizon, self.feature_of = u_T_table, horizon, feature_of
        self.n_states, self.n_actions = P.shape[0], P.shape[1]
        S, A = self.n_states, self.n_actions
        states = np.arange(S)
        if feature_of == "next-state":
            self.feature_table = featurize(states, np.zeros(S, int), states)
        else:
            s, a = np.meshgrid(states, np.arange(A), indexing="ij")
            self.feature_table = featurize(s, a, s)

    def absorbing(self) -> EnumerableTableModel:
        """This model with termination read as absorbing (``termination: absorb``): a terminal
        state loops on itself for the rest of the horizon, known exactly (``u_T`` 0 there), so
        its reward and penalties accrue every remaining decision and no episode ends early."""
        model = copy.copy(self)
        ends = self._terminal
        P = self._P.copy()
        P[ends] = 0.0
        P[ends, :, np.flatnonzero(ends)] = 1.0
        u_T = np.array(self.u_T_table, dtype=float)
        u_T[ends] = 0.0
        model._P, model._terminal, model.u_T_table = P, np.zeros_like(ends), u_T
        return model

    @property
    def P(self) -> np.ndarray:
        return self._P

    @property
    def init(self) -> np.ndarray:
        return self._init

    @property
    def terminal(self) -> np.ndarray:
        return self._terminal

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``u_T`` of states ``obs`` and actions ``actions`` (any broadcasting index arrays)."""
        return self.u_T_table[np.asarray(obs, dtype=int), np.asarray(actions, dtype=int)]

    def member_rewards(self, rewards: RewardModel) -> np.ndarray:
        """(E, S, A) each reward member's expected step reward under ``T_hat``."""
        table = rewards.step_rewards(self.feature_table)
        if self.feature_of == "next-state":
            return np.einsum("sat,et->esa", self.P, table)
        return table

    def reward_uncertainty(self, rewards: RewardModel) -> np.ndarray:
        """u_R: (S, A) max pairwise |R_i − R_j| (next-state features: its expectation)."""
        u = reward_uncertainty(rewards.step_rewards(self.feature_table))
        return self.P @ u if self.feature_of == "next-state" else u

    def objective_of(self, terms: ObjectiveTerms) -> Objective:
        """``terms`` as an (S, A) table: the true reward in expectation under ``T_hat`` (its exact
        table), or the reward members' on the model's features."""
        if terms.base is not None:
            table = self._true_table(terms.base)
        else:
            assert terms.rewards is not None, "an objective needs rewards or a base"
            members = self.member_rewards(terms.rewards)
            table = members.mean(axis=0) if terms.member is None else members[terms.member]
        if terms.lambda_R:
            assert terms.rewards is not None, "lambda_R needs rewards"
            table = table - terms.lambda_R * self.reward_uncertainty(terms.rewards)
        if terms.transition_coef:
            table = table + terms.transition_coef * self.u_T_table
        return Objective(table=table)

    def _true_table(self, base: TrueReward) -> np.ndarray:
        """(S, A) expected true reward of a decision under ``T_hat``."""
        R = base.table
        if R is None:
            S, A = self.n_states, self.n_actions
            s, a, s_next = np.meshgrid(np.arange(S), np.arange(A), np.arange(S), indexing="ij")
            R = base.step(s, a, s_next, np.zeros_like(s))
        R = np.asarray(R, dtype=float)
        return np.array(R) if R.ndim == 2 else np.einsum("sat,sat->sa", self.P, R)

    def as_mdp(self, objective: Objective) -> TabularMDP:
        """The learned MDP paying ``objective.table``."""
        assert objective.table is not None, "an enumerable model's objective has a table"
        return TabularMDP(self.P, objective.table, self.init, self.horizon, self.terminal)

    def simulate(self, policy: Policy, n: int, rng: np.random.Generator,
                 horizon: int | None = None) -> Trajectories:
        """``n`` rollouts of ``policy`` in ``T_hat`` of at most ``horizon`` decisions (default the
        model's; source ``"simulated"``); episodes stop on terminal states."""
        P, init, terminal = self.P, self.init, self.terminal

        def start(k: int, rng: np.random.Generator) -> np.ndarray:
            return inverse_cdf(np.broadcast_to(init, (k, len(init))), rng.random(k))

        def step(obs: np.ndarray, actions: np.ndarray, alive: np.ndarray, rng: np.random.Generator):
            nxt = inverse_cdf(P[obs, actions], rng.random(len(obs)))
            return nxt, terminal[nxt]

        return rollout(start, step, policy, n, horizon or self.horizon, rng, "simulated")
