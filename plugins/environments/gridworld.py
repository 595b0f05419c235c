"""Gridworld (paper Appendix D, Fig. 8): 4×4 cells, 5 actions, ``H = 10``: 11 decisions.

Cell ``(row, col)`` is state ``4·row + col``; start (0, 0). Rewards: (3,3) +10;
(0,2), (0,3), (1,2), (1,3) −1; (2,1) +20 but walled in on all four sides.
A move goes in its direction w.p. 0.9 and the other 0.1 is shared equally by
the other feasible directions; a direction that leaves the grid or crosses
the wall is infeasible and its mass is shared equally among the feasible
ones (so a move into a wall spreads all its mass over the feasible
directions). ``stay`` keeps the cell w.p. 1.

Reading ``horizon``: ``H+1`` (the default: ``τ = (s0, a0, …, sH, aH)`` as the paper writes it,
the rule every environment of the paper follows) or ``H`` (10 decisions, the harness's reading
before; docs/algorithms.md, "Readings").

Dataset ``paper``: 150 episodes of the ε-optimal behaviour (ε = 0.1: the
optimal time-dependent action w.p. 0.9, else uniform over the 5 actions).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pbrl_bench import (
    EnvironmentDefaults,
    MDPEnvironment,
    TabularMDP,
    backward_induction,
    grid_svg,
    register_gym,
    steps_table,
)

SIZE = 4
N_STATES = SIZE * SIZE
ACTIONS = ("up", "left", "down", "right", "stay")
MOVES = {0: (-1, 0), 1: (0, -1), 2: (1, 0), 3: (0, 1)}
WALLED = (2, 1)
REWARDS = {(3, 3): 10.0, (0, 2): -1.0, (0, 3): -1.0, (1, 2): -1.0, (1, 3): -1.0, (2, 1): 20.0}
SUCCESS, EPSILON = 0.9, 0.1
GYM_ID = "pbrl_bench/Gridworld-v0"
PAPER_H = 10
HORIZONS = {"H+1": PAPER_H + 1, "H": PAPER_H}
"""The ``horizon`` reading -> decisions per episode."""


def _target(cell: tuple[int, int], direction: int) -> tuple[int, int] | None:
    """The cell a move reaches, or None when it leaves the grid or crosses the wall."""
    r, c = cell[0] + MOVES[direction][0], cell[1] + MOVES[direction][1]
    if not (0 <= r < SIZE and 0 <= c < SIZE) or WALLED in (cell, (r, c)):
        return None
    return r, c


def move_probabilities(cell: tuple[int, int], direction: int) -> dict[tuple[int, int], float]:
    """Next-cell distribution of a move from ``cell``."""
    feasible = {d: t for d in MOVES if (t := _target(cell, d)) is not None}
    if not feasible:
        return {cell: 1.0}
    if direction not in feasible:
        return {t: 1.0 / len(feasible) for t in feasible.values()}
    others = [d for d in feasible if d != direction]
    probs = {feasible[direction]: SUCCESS if others else 1.0}
    for d in others:
        probs[feasible[d]] = probs.get(feasible[d], 0.0) + (1 - SUCCESS) / len(others)
    return probs


def gridworld_mdp(horizon: int = PAPER_H + 1) -> TabularMDP:
    """The exact MDP of ``horizon`` decisions: P (S, A, S), state rewards R (S, A)."""
    P = np.zeros((N_STATES, len(ACTIONS), N_STATES))
    for s in range(N_STATES):
        cell = divmod(s, SIZE)
        P[s, 4, s] = 1.0
        for a in MOVES:
            for (r, c), p in move_probabilities(cell, a).items():
                P[s, a, r * SIZE + c] += p
    state_reward = np.zeros(N_STATES)
    for (r, c), value in REWARDS.items():
        state_reward[r * SIZE + c] = value
    R = np.repeat(state_reward[:, None], len(ACTIONS), axis=1)
    return TabularMDP(P, R, np.eye(N_STATES)[0], horizon)


def make_gym_env(horizon: int = PAPER_H + 1):
    from pbrl_bench import MDPGymEnv

    return MDPGymEnv(gridworld_mdp(horizon))


class Gridworld(MDPEnvironment):
    horizon = HORIZONS["H+1"]
    r_max = 20.0
    feature_dim = N_STATES
    gym_id = GYM_ID
    trial_memory_mb = 650  # peak RSS of one trial, benchmarks/trial_memory.py
    defaults = EnvironmentDefaults(transition_model="mlp", labeller="bradley-terry", learner="tabular-dp")
    readings = {**MDPEnvironment.readings, "horizon": tuple(HORIZONS)}
    readings_before = {"horizon": "H"}

    def build_mdp(self) -> TabularMDP:
        return gridworld_mdp(self.horizon)

    def _readings_changed(self) -> None:
        super()._readings_changed()
        self.horizon = HORIZONS[self.reading("horizon")]

    def dataset_tag(self, variant: str) -> str:
        """Episodes have the horizon's length: named where it is not the one of datasets built
        before the reading (10 decisions), so those keep their ids."""
        return f"h{self.horizon}" if self.reading("horizon") != "H" else ""

    def make(self):
        return gym.make(self.gym_id, horizon=self.horizon)

    def behaviour(self, variant: str):
        mdp = self.tabular_mdp()
        optimal, _ = backward_induction(mdp.P, mdp.expected_reward(), mdp.horizon)

        def eps_optimal(observations: list[int], t: int, rng: np.random.Generator) -> int:
            if rng.random() < EPSILON:
                return int(rng.integers(len(ACTIONS)))
            return int(optimal[t, observations[-1]])

        return eps_optimal, 150

    def describe(self, obs) -> str:
        row, col = divmod(int(obs), SIZE)
        return f"cell ({row}, {col})"

    def render_trajectory(self, observations: np.ndarray, actions: np.ndarray) -> str:
        """The grid with the path and the step numbers at each cell; the rewarded cells coloured
        and labelled (+10, −1, and +20 walled in), the steps folded below."""
        path = [divmod(int(s), SIZE) for s in observations]
        fills = {cell: "#cdeccd" if value > 0 else "#f6d0d0" for cell, value in REWARDS.items()}
        labels = {cell: f"{value:+g}" for cell, value in REWARDS.items()}
        picture = grid_svg(SIZE, SIZE, path, fills, labels, walled=[WALLED])
        return picture + steps_table(observations, actions, self.describe, lambda a: ACTIONS[int(a)])


register_gym(GYM_ID, "pbrl_bench_plugins.environments.gridworld:make_gym_env")
