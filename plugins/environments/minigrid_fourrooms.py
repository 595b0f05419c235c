"""``minigrid-fourrooms``: MiniGrid-FourRooms-v0 with one fixed wall layout (readings in MINIGRID.md).

The true env is minigrid's ``FourRoomsEnv`` (19×19, ``max_steps`` 100, reward
``1 − 0.9·step/max_steps`` on reaching the goal) with two changes the paper's
setting needs: the four door gaps are fixed (drawn once from ``LAYOUT_SEED``)
instead of redrawn every episode, and the action space is left / right /
forward (the four unused actions dropped). The agent (cell and direction) and
the goal are placed at random every episode, as in minigrid.

Observations are a ``Dict``: ``image`` (7, 7, 3) uint8, the egocentric view,
and ``state`` (5,) = (agent x, agent y, agent direction, goal x, goal y), the
compact state models and policies use (``observation_key``). Datasets record
both; rollouts and evaluation use an instance that skips the image.
"""

from __future__ import annotations

import functools
from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
from minari.data_collector import EpisodeBuffer
from minigrid.core.grid import Grid
from minigrid.core.world_object import Goal
from minigrid.envs.fourrooms import FourRoomsEnv

from pbrl_bench import BatchStep, Environment, EnvironmentDefaults, Policy, grid_svg, register_gym, steps_table
from pbrl_bench_plugins.environments.minigrid_features import CompactStateFeatures

SIZE = 19
MAX_STEPS = 100
LAYOUT_SEED = 0
NVEC = (SIZE, SIZE, 4, SIZE, SIZE)
DIRECTIONS = ("east", "south", "west", "north")  # minigrid's DIR_TO_VEC order
MOVES = np.array([(1, 0), (0, 1), (-1, 0), (0, -1)])
LEFT, RIGHT, FORWARD = 0, 1, 2
EPSILON = {"d4rl": 0.3, "expert": 0.1}
D4RL_TRANSITIONS = 100_000
EXPERT_EPISODES = 1_000
GYM_ID = "pbrl-bench/MiniGrid-FourRooms-Fixed-v0"


def door_cells(layout_seed: int = LAYOUT_SEED) -> list[tuple[int, int]]:
    """The four door gaps, drawn in minigrid's order and ranges from ``layout_seed``."""
    rng = np.random.default_rng(layout_seed)
    half = SIZE // 2
    return [
        (half, int(rng.integers(1, half))),
        (int(rng.integers(1, half)), half),
        (int(rng.integers(half + 1, SIZE - 1)), half),
        (half, int(rng.integers(half + 1, SIZE - 1))),
    ]


def free_cells() -> np.ndarray:
    """(SIZE, SIZE) bool indexed [x, y]: True where the agent can stand."""
    free = np.ones((SIZE, SIZE), bool)
    free[[0, -1], :] = free[:, [0, -1]] = False
    free[SIZE // 2, :] = free[:, SIZE // 2] = False
    for x, y in door_cells():
        free[x, y] = True
    return free


class FixedFourRoomsEnv(FourRoomsEnv):
    """FourRooms with fixed doors, three actions and ``{"image", "state"}`` observations."""

    def __init__(self, render_mode: str | None = None, image: bool = True):
        super().__init__(max_steps=MAX_STEPS, render_mode=render_mode)
        self.action_space = gym.spaces.Discrete(3)
        spaces = {"image": self.observation_space["image"]} if image else {}
        self.observation_space = gym.spaces.Dict({**spaces, "state": gym.spaces.MultiDiscrete(NVEC)})
        self._image = image
        self._doors = door_cells()

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        self.grid.wall_rect(0, 0, width, height)
        self.grid.vert_wall(width // 2, 0)
        self.grid.horz_wall(0, height // 2)
        for cell in self._doors:
            self.grid.set(*cell, None)
        self.place_agent()
        self.goal_pos = tuple(int(v) for v in self.place_obj(Goal()))

    def gen_obs(self) -> dict[str, np.ndarray]:
        x, y = self.agent_pos
        state = np.array([x, y, self.agent_dir, *self.goal_pos], dtype=np.int64)
        if not self._image:
            return {"state": state}
        return {"image": super().gen_obs()["image"], "state": state}


register_gym(GYM_ID, f"{__name__}:FixedFourRoomsEnv")


def step_compact(state: np.ndarray, action: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The true deterministic move of compact states (N, 5) under actions (N,) -> (N, 5)."""
    state = np.array(state, dtype=np.int64)
    d = state[:, 2]
    ahead = state[:, :2] + MOVES[d]
    forward = (action == FORWARD) & free[ahead[:, 0], ahead[:, 1]]
    state[forward, :2] = ahead[forward]
    state[:, 2] = np.where(action == LEFT, (d - 1) % 4, np.where(action == RIGHT, (d + 1) % 4, d))
    return state


@functools.lru_cache(maxsize=1)
def shortest_path_actions() -> np.ndarray:
    """(SIZE, SIZE, SIZE, SIZE, 4) int8 indexed [target x, target y, x, y, dir]: the first
    action of a shortest path to the target cell (ties: left < right < forward), by a
    backward breadth-first search over (x, y, dir) per target."""
    free = free_cells()
    cells = np.argwhere(free)
    table = np.zeros((SIZE, SIZE, SIZE, SIZE, 4), np.int8)
    for tx, ty in cells:
        dist = np.full((SIZE, SIZE, 4), np.iinfo(np.int32).max, np.int64)
        dist[tx, ty, :] = 0
        queue = deque((tx, ty, d) for d in range(4))
        while queue:
            x, y, d = queue.popleft()
            here = dist[x, y, d] + 1
            behind = (x - MOVES[d][0], y - MOVES[d][1])
            for px, py, pd in ((x, y, (d + 1) % 4), (x, y, (d - 1) % 4), (*behind, d)):
                if free[px, py] and dist[px, py, pd] > here and (px, py) != (tx, ty):
                    dist[px, py, pd] = here
                    queue.append((px, py, pd))
        states = np.array([(x, y, d, tx, ty) for x, y in cells for d in range(4)])
        after = np.stack([step_compact(states, np.full(len(states), a), free) for a in range(3)])
        cost = dist[after[..., 0], after[..., 1], after[..., 2]]
        table[tx, ty, states[:, 0], states[:, 1], states[:, 2]] = cost.argmin(axis=0)
    return table


class ShortestPathPolicy(Policy):
    """``pi-star``: the first action of a shortest path to the goal (exact, by BFS)."""

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.int64)
        return shortest_path_actions()[obs[:, 3], obs[:, 4], obs[:, 0], obs[:, 1], obs[:, 2]].astype(np.int64)


class MiniGridFourRooms(Environment):
    """MiniGrid-FourRooms (docs/environments.md) on the compact state.

    Datasets: ``d4rl`` (ε-noisy shortest paths to random target cells, a new
    target whenever one is reached, episodes until ``D4RL_TRANSITIONS``
    transitions) and ``expert`` (ε-noisy shortest paths to the goal,
    ``EXPERT_EPISODES`` episodes); ε per variant in ``EPSILON``. Features of a
    step are those of its next state (``FEATURES``).
    """

    horizon = MAX_STEPS
    r_max = 1.0
    feature_of = "next-state"
    FEATURES = ("at goal", "x", "y", "goal x", "goal y", "goal x − x", "goal y − y", "|goal − agent|₁",
                *(f"facing {d}" for d in DIRECTIONS))
    feature_dim = len(FEATURES)
    dataset_variants = ("expert", "d4rl")
    observation_key = "state"
    time_dependent_reward = True
    evaluation_episodes = 800
    trial_memory_mb = 3000  # peak RSS of one trial, benchmarks/trial_memory.py
    defaults = EnvironmentDefaults(
        transition_model="factored", labeller="bradley-terry", learner="factored-dp", batch_size=10, lambda_T=0.3,
        model_options={"joint": ((0, 1),), "relative": ((0, 3), (1, 4))},
    )

    @property
    def observation_space(self) -> gym.Space:
        return gym.spaces.MultiDiscrete(NVEC)

    @property
    def action_space(self) -> gym.Space:
        return gym.spaces.Discrete(3)

    def make(self) -> gym.Env:
        return gym.make(GYM_ID)

    def make_for_models(self) -> gym.Env:
        """The same env without rendering the egocentric image (4× faster steps), reduced to ``state``."""
        env = gym.make(GYM_ID, image=False)
        return gym.wrappers.TransformObservation(env, lambda obs: obs["state"], self.observation_space)

    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return self.featurizer()(obs, actions, next_obs)

    def featurizer(self) -> CompactStateFeatures:
        return CompactStateFeatures(SIZE)

    def reward(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, t=None) -> np.ndarray:
        """``1 − 0.9·(t + 1)/max_steps`` on the step that reaches the goal, else 0."""
        s = np.asarray(next_obs)
        at_goal = (s[..., 0] == s[..., 3]) & (s[..., 1] == s[..., 4])
        return np.where(at_goal, 1.0 - 0.9 * (np.asarray(t) + 1) / MAX_STEPS, 0.0)

    def terminal(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """Entering the goal ends the episode."""
        s = np.asarray(next_obs)
        return (s[..., 0] == s[..., 3]) & (s[..., 1] == s[..., 4])

    def feasible(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """The dynamics are deterministic: a step is feasible iff the agent stands on a free cell
        and the next observation is the true move (walls, turns) with the goal unchanged."""
        obs = np.asarray(obs, np.int64).reshape(-1, 5)
        next_obs = np.asarray(next_obs, np.int64).reshape(-1, 5)
        free = free_cells()
        inside = ((obs[:, :2] >= 0) & (obs[:, :2] < SIZE)).all(axis=1)
        on_free = inside & free[np.clip(obs[:, 0], 0, SIZE - 1), np.clip(obs[:, 1], 0, SIZE - 1)]
        ok = np.zeros(len(obs), bool)
        true_next = step_compact(obs[on_free], np.asarray(actions).reshape(-1)[on_free], free)
        ok[on_free] = (true_next == next_obs[on_free]).all(axis=1)
        return ok.reshape(np.shape(actions))

    def vector_step(self) -> BatchStep:
        """``step_compact`` (turns, walls) and the goal's end: the compact state determines the move,
        so evaluation steps its 800 episodes at once instead of minigrid's ``step`` one by one."""
        free = free_cells()

        def step(obs: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            next_obs = step_compact(obs, actions, free)
            return next_obs, self.terminal(obs, actions, next_obs)

        return step

    def optimal_policy(self) -> Policy:
        return ShortestPathPolicy()

    def describe(self, obs: Any) -> str:
        x, y, d, gx, gy = (int(v) for v in np.asarray(obs))
        return f"agent ({x}, {y}) facing {DIRECTIONS[d]}; goal ({gx}, {gy})"

    def render_trajectory(self, observations: np.ndarray, actions: np.ndarray) -> str:
        """The four rooms (walls dark, the goal green) with the agent's path; the steps folded below."""
        obs = np.asarray(observations, dtype=np.int64)
        free = free_cells()
        fills = {(y, x): "#555" for x in range(SIZE) for y in range(SIZE) if not free[x, y]}
        fills[int(obs[0, 4]), int(obs[0, 3])] = "#8fd18f"
        path = [(int(y), int(x)) for x, y in obs[:, :2]]
        names = ("left", "right", "forward")
        return (grid_svg(SIZE, SIZE, path, fills, numbers=False)
                + steps_table(observations, actions, self.describe, lambda a: names[int(a)]))

    def generate_episodes(self, variant: str, seed: int) -> list[EpisodeBuffer]:
        env = self.make()
        rng = np.random.default_rng(seed)
        table = shortest_path_actions()
        cells = np.argwhere(free_cells())
        episodes: list[EpisodeBuffer] = []
        n_transitions = 0
        while (n_transitions < D4RL_TRANSITIONS) if variant == "d4rl" else (len(episodes) < EXPERT_EPISODES):
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
            target = obs["state"][3:] if variant == "expert" else cells[rng.integers(len(cells))]
            frames, actions, rewards, terms, truncs = [obs], [], [], [], []
            for _ in range(self.horizon):
                x, y, d = obs["state"][:3]
                if variant == "d4rl" and (x, y) == tuple(target):
                    target = cells[rng.integers(len(cells))]
                greedy = int(table[target[0], target[1], x, y, d])
                action = int(rng.integers(3)) if rng.random() < EPSILON[variant] else greedy
                obs, reward, terminated, truncated, _ = env.step(action)
                frames.append(obs)
                actions.append(action)
                rewards.append(float(reward))
                terms.append(bool(terminated))
                truncs.append(bool(truncated and not terminated))
                if terminated or truncated:
                    break
            episodes.append(EpisodeBuffer(
                id=len(episodes),
                observations={key: np.stack([f[key] for f in frames]) for key in ("image", "state")},
                actions=np.asarray(actions), rewards=np.asarray(rewards),
                terminations=np.asarray(terms), truncations=np.asarray(truncs), infos={},
            ))
            n_transitions += len(actions)
        env.close()
        return episodes
