"""Exact finite-horizon tabular MDPs: planning, evaluation and a gymnasium env."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench.api.policy import TabularPolicy, inverse_cdf
from pbrl_bench.api.tabular import TabularMDP


def backward_induction(
    P: np.ndarray, R: np.ndarray, horizon: int, terminal: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal finite-horizon planning.

    P: (S, A, S); R: (S, A) expected reward; terminal: (S,) bool (value 0 once entered).
    Returns (actions (H, S) int greedy policy, Q (H, S, A)). Ties go to the lowest action.
    """
    n_states, n_actions = R.shape
    keep = np.ones(n_states) if terminal is None else (~terminal).astype(float)
    value = np.zeros(n_states)
    Q = np.zeros((horizon, n_states, n_actions))
    for t in reversed(range(horizon)):
        Q[t] = R + P @ (keep * value)
        value = Q[t].max(axis=1)
    return Q.argmax(axis=2), Q


def greedy_probs(actions: np.ndarray, n_actions: int) -> np.ndarray:
    """(H, S) action indices -> (H, S, A) one-hot action probabilities."""
    return np.eye(n_actions)[actions]


def optimal_policy_of(mdp: TabularMDP) -> TabularPolicy:
    """The optimal time-dependent greedy policy of ``mdp`` (its own reward, terminal states
    respected; ties to the lowest action), by :func:`backward_induction`."""
    actions, _ = backward_induction(mdp.P, mdp.expected_reward(), mdp.horizon, mdp.terminal)
    return TabularPolicy(greedy_probs(actions, mdp.n_actions))


def policy_value(mdp: TabularMDP, probs: np.ndarray, P: np.ndarray | None = None) -> float:
    """Exact expected return of a policy ``probs`` (H, S, A) in ``mdp``.

    ``P`` overrides the transitions (the reward is still ``mdp``'s, taken in expectation).
    """
    P = mdp.P if P is None else P
    R = mdp.expected_reward(P)
    alive = (~mdp.terminal_mask).astype(float)
    occupancy = mdp.init * alive
    total = 0.0
    for t in range(mdp.horizon):
        state_action = occupancy[:, None] * probs[t]
        total += float((state_action * R).sum())
        occupancy = np.einsum("sa,sat->t", state_action, P) * alive
    return total


class MDPGymEnv(gym.Env):
    """A gymnasium env that samples a :class:`TabularMDP` (the true MDP of an environment
    plugin, or a learned one an RL learner trains in).

    The reward of a step is ``R[s, a]`` or ``R[s, a, s']``; the episode
    terminates on a terminal state. With ``markov=False`` observations are state
    indices and the episode is truncated after ``horizon`` decisions. With
    ``markov=True`` an observation is (S + 1,) float32, the one-hot state then
    ``t / horizon``, so the finite-horizon problem is Markov, and reaching the
    horizon is reported as a termination (the finite-horizon value there is 0),
    so a learner does not bootstrap past ``H``. Draws use :func:`inverse_cdf`.
    """

    metadata = {"render_modes": []}

    def __init__(self, mdp: TabularMDP, markov: bool = False):
        self.mdp, self.markov = mdp, markov
        if markov:
            self.observation_space = gym.spaces.Box(0.0, 1.0, (mdp.n_states + 1,), np.float32)
        else:
            self.observation_space = gym.spaces.Discrete(mdp.n_states)
        self.action_space = gym.spaces.Discrete(mdp.n_actions)
        self._state = 0
        self._t = 0

    def observation(self, state: int, t: int) -> Any:
        """What the agent sees of ``state`` at decision ``t``."""
        if not self.markov:
            return state
        obs = np.zeros(self.mdp.n_states + 1, np.float32)
        obs[state] = 1.0
        obs[-1] = t / self.mdp.horizon
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._state = int(inverse_cdf(self.mdp.init, self.np_random.random()))
        self._t = 0
        return self.observation(self._state, 0), {}

    def step(self, action):
        s, a = self._state, int(action)
        nxt = int(inverse_cdf(self.mdp.P[s, a], self.np_random.random()))
        reward = float(self.mdp.R[s, a] if self.mdp.R.ndim == 2 else self.mdp.R[s, a, nxt])
        self._state, self._t = nxt, self._t + 1
        terminated = bool(self.mdp.terminal_mask[nxt])
        at_horizon = self._t >= self.mdp.horizon
        if self.markov:
            return self.observation(nxt, self._t), reward, terminated or at_horizon, False, {}
        return nxt, reward, terminated, at_horizon and not terminated, {}
