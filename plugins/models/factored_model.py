"""The learned model of an environment with factored discrete observations (MultiDiscrete)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pbrl_bench import (
    FactoredModel,
    Featurizer,
    Objective,
    ObjectiveRecipe,
    ObjectiveTerms,
    Policy,
    RewardEnsemble,
    Trajectories,
    learned_reward,
    rollout,
    step_objective,
)
from pbrl_bench_plugins.models.factored import FactoredTransitionEnsemble


@dataclass(frozen=True)
class StateGrid:
    """The enumerated states a planner works on: every combination of each factor's
    values seen in the data (``values[f]`` sorted), ``S`` rows; row ``S`` stands for
    any state outside (value 0, absorbing)."""

    values: tuple[np.ndarray, ...]

    @functools.cached_property
    def states(self) -> np.ndarray:
        """(S, F) every enumerated state, in row order."""
        mesh = np.meshgrid(*self.values, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    @property
    def n_states(self) -> int:
        return int(np.prod([len(v) for v in self.values]))

    @functools.cached_property
    def _positions(self) -> tuple[tuple[int, np.ndarray], ...]:
        """Per factor ``(low, table)``: ``table[v - low]`` is value v's position in ``values[f]``,
        -1 for a value between the lowest and the highest that is not in it; the last entry (-1)
        stands for every value outside that range."""
        tables = []
        for values in self.values:
            table = np.full(int(values[-1] - values[0]) + 2, -1, np.int64)
            table[values - values[0]] = np.arange(len(values))
            tables.append((int(values[0]), table))
        return tuple(tables)

    def index(self, obs: np.ndarray) -> np.ndarray:
        """obs (N, F) -> (N,) row of each state, ``S`` when outside the grid (a table lookup per
        factor: a policy's ``act`` calls this at every step of a true rollout)."""
        obs = np.asarray(obs, dtype=np.int64)
        rows = np.zeros(len(obs), np.int64)
        inside = np.ones(len(obs), bool)
        for f, (low, table) in enumerate(self._positions):
            pos = table[np.minimum(np.maximum(obs[:, f] - low, -1), len(table) - 1)]
            inside &= pos >= 0
            rows = rows * len(self.values[f]) + pos
        return np.where(inside, rows, self.n_states)


class FactoredEnsembleModel(ObjectiveRecipe, FactoredModel):
    """``T_hat`` (the member mean), ``u_T`` and the objectives of a factored learned model.

    Learners use it in two ways: ``objective(...).fn`` pays the objective on
    sampled steps (``vec_env``, ``simulate``: PPO, Sim-OPRL's rollouts), and
    ``planning_tables`` enumerates ``grid`` for exact-in-the-mode planning
    (each (s, a)'s most likely next state and its end probability).
    """

    def __init__(self, ensemble: FactoredTransitionEnsemble, data: Trajectories, horizon: int, r_max: float,
                 featurize: Featurizer, feature_of: str):
        self.ensemble, self.horizon, self.r_max = ensemble, horizon, r_max
        self.featurize, self.feature_of = featurize, feature_of
        seen = data.observations.reshape(-1, len(ensemble.nvec))
        self.grid = StateGrid(tuple(np.unique(seen[:, f]) for f in range(seen.shape[1])))
        self.n_actions = ensemble.n_actions
        self.nvec = ensemble.nvec

    def state_index(self, obs: np.ndarray) -> np.ndarray:
        """obs (N, F) -> (N,) row of ``grid``, ``S`` when outside it."""
        return self.grid.index(obs)

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """(N,) ``r_max`` × the members' disagreement at (obs (N, F), actions (N,))."""
        return self.r_max * self.ensemble.disagreement(obs, actions)

    def objective_of(self, terms: ObjectiveTerms) -> Objective:
        """``fn(obs, actions, next_obs, t)`` paying ``terms`` step by step."""
        return step_objective(terms, self.featurize, self.u_T)

    @functools.cached_property
    def _grid_model(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """next row (S, A), end probability (S, A) and u_T (S, A) on the grid (mode of ``T_hat``)."""
        S, A = self.grid.n_states, self.n_actions
        states = self.grid.states
        nxt = np.empty((S, A), np.int64)
        end = np.empty((S, A), np.float32)
        u = np.empty((S, A), np.float32)
        for a in range(A):
            actions = np.full(S, a)
            moves, ends = self.ensemble.predict(states, actions)
            best = moves.mean(axis=0).argmax(axis=-1)
            nxt[:, a] = self.grid.index((states + best - 1) % self.ensemble.nvec)
            end[:, a] = ends.mean(axis=0)
            u[:, a] = self.r_max * self.ensemble.disagreement_of(moves, ends)
        return nxt, end, u

    def planning_tables(self, objective: Objective) -> tuple[np.ndarray, np.ndarray, Callable[[int], np.ndarray]]:
        """(next row (S, A), end probability (S, A), t -> reward (S, A)) of ``objective`` on ``grid``.

        Rewards of next-state features are evaluated once per grid state.
        """
        terms = objective.terms
        assert terms is not None, "a factored model's objective carries its terms"
        nxt, end, u = self._grid_model
        states = self.grid.states
        S, A = nxt.shape
        padded = np.concatenate([states, states[:1]])  # a placeholder for the outside row
        outside = nxt == S  # moves off the grid pay nothing and end there
        penalty = terms.transition_coef * u if terms.transition_coef else 0.0
        if terms.base is not None:
            s_rows = np.repeat(states, A, axis=0)
            a_rows = np.tile(np.arange(A), S)
            n_rows = padded[nxt.ravel()]

            def reward_at(t: int) -> np.ndarray:
                r = terms.base.step(s_rows, a_rows, n_rows, np.full(len(s_rows), t)).reshape(S, A)
                return np.where(outside, 0.0, r) + penalty

            return nxt, end, reward_at
        if self.feature_of == "next-state":
            table = learned_reward(terms, self._state_rewards(terms.rewards, padded))[nxt]
        else:
            s_rows, a_rows = np.repeat(states, A, axis=0), np.tile(np.arange(A), S)
            members = terms.rewards.step_rewards(self.featurize(s_rows, a_rows, padded[nxt.ravel()]))
            table = learned_reward(terms, members).reshape(S, A)
        table = np.where(outside, 0.0, table) + penalty
        return nxt, end, lambda t: table

    def _state_rewards(self, rewards: RewardEnsemble, padded: np.ndarray) -> np.ndarray:
        """(E, S + 1) every member's reward of entering each grid row, kept until ``rewards`` is refit."""
        key = (id(rewards), rewards.n_fits)
        if getattr(self, "_state_rewards_key", None) != key:
            self._state_rewards_value = rewards.step_rewards(
                self.featurize(padded, np.zeros(len(padded), int), padded)
            )
            self._state_rewards_key = key
        return self._state_rewards_value

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, F) draws from the data's start observations."""
        init = self.ensemble.init_
        return init[rng.integers(len(init), size=n)]

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
        """A draw of next obs (N, F) and ends (N,) bool from the member mean ``T_hat``."""
        return self.ensemble.sample(obs, actions, rng)

    def simulate(self, policy: Policy, n: int, rng: np.random.Generator,
                 horizon: int | None = None) -> Trajectories:
        """``n`` rollouts of ``policy`` in ``T_hat`` of at most ``horizon`` decisions (default the
        model's; source ``"simulated"``)."""
        return rollout(self.start_states, lambda o, a, alive, rng: self.step(o, a, rng), policy, n,
                       horizon or self.horizon, rng, "simulated")
