"""Star MDP (paper Appendix D, Fig. 7): 5 states, 4 actions, 4 decisions (``H = 3``).

Arrows succeed w.p. 0.9 (else the state stays); every other (state, action)
keeps the state. State rewards ``R(s4)=10, R(s2)=6, R(s3)=-1``, else 0.
Readings: ``horizon``: ``H+1`` (the default: the paper's ``H=3`` with ``τ = (s0, a0, …, s3, a3)``
is 4 decisions, the rule every environment of the paper follows) or ``H`` (3); ``reward``:
``state-entered`` (the default: a decision is paid ``R(s')`` of the state it enters) or
``decision-state`` (paid ``R(s)`` of the state it is taken in, so the last state of an
episode is never paid: no offline return contains ``R(s2)``; docs/algorithms.md, "Readings").

Datasets:
    ``paper``: 40 episodes of the behaviour that covers only (s0, s1, s3) and
        (s3, s1, s2): a0 at s0; a3 at s1 until s3 was visited this episode, then
        a0; a2 at s3; a0 elsewhere. s4 is never seen, (s1, a2) never tried.
    ``size-N``: the same behaviour for N episodes (paper Fig. 3a).
    ``mix-Q``: 40 episodes, each drawn from the optimal policy with probability Q
        and from the ``paper`` behaviour otherwise (paper Fig. 3b: Q = 1 is the
        fully optimal dataset; small Q a large density-ratio coefficient
        ``sup d^{π*}(s,a) / d^{π_β}(s,a)``, computed exactly by
        :meth:`StarMDP.dataset_coordinate`).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pbrl_bench import (
    EnvironmentDefaults,
    MDPEnvironment,
    PbrlBenchError,
    TabularMDP,
    backward_induction,
    register_gym,
    state_chips,
)

N_STATES, N_ACTIONS = 5, 4
ARROWS = {(0, 0): 1, (1, 1): 0, (1, 0): 2, (2, 1): 1, (1, 3): 3, (3, 2): 1, (1, 2): 4, (4, 3): 1}
STATE_REWARD = np.array([0.0, 0.0, 6.0, -1.0, 10.0])
SUCCESS = 0.9
GYM_ID = "pbrl_bench/StarMDP-v0"
PAPER_H = 3
HORIZONS = {"H+1": PAPER_H + 1, "H": PAPER_H}
"""The ``horizon`` reading -> decisions per episode (docs/algorithms.md, "Readings")."""


def star_mdp(reward: str = "state-entered", horizon: int = PAPER_H + 1) -> TabularMDP:
    """The exact MDP of ``horizon`` decisions; ``reward``: ``state-entered`` ``R (S, A, S) = R(s')``
    or ``decision-state`` ``R (S, A) = R(s)``."""
    P = np.zeros((N_STATES, N_ACTIONS, N_STATES))
    for s in range(N_STATES):
        for a in range(N_ACTIONS):
            if (s, a) in ARROWS:
                P[s, a, ARROWS[s, a]] = SUCCESS
                P[s, a, s] = 1 - SUCCESS
            else:
                P[s, a, s] = 1.0
    if reward == "state-entered":
        R = np.broadcast_to(STATE_REWARD, (N_STATES, N_ACTIONS, N_STATES)).copy()
    else:
        R = np.repeat(STATE_REWARD[:, None], N_ACTIONS, axis=1)
    init = np.eye(N_STATES)[0]
    return TabularMDP(P, R, init, horizon)


def paper_action(state: int, seen_s3: bool) -> int:
    """The ``paper`` behaviour's action in ``state``, given whether s3 was visited."""
    if state == 1:
        return 0 if seen_s3 else 3
    return 2 if state == 3 else 0


def paper_behaviour(observations: list[int], t: int, rng: np.random.Generator) -> int:
    return paper_action(observations[-1], 3 in observations)


def paper_occupancy(mdp: TabularMDP) -> np.ndarray:
    """(S, A) expected visits of the ``paper`` behaviour, exact.

    The behaviour depends on (state, whether s3 was visited), a Markov chain on
    that augmented state.
    """
    dist = np.zeros((N_STATES, 2))
    dist[0, 0] = 1.0
    visits = np.zeros((N_STATES, N_ACTIONS))
    for _ in range(mdp.horizon):
        nxt = np.zeros_like(dist)
        for s in range(N_STATES):
            for seen in (0, 1):
                if dist[s, seen] == 0:
                    continue
                a = paper_action(s, bool(seen))
                visits[s, a] += dist[s, seen]
                for t, p in enumerate(mdp.P[s, a]):
                    nxt[t, int(seen or t == 3)] += dist[s, seen] * p
        dist = nxt
    return visits


def policy_occupancy(mdp: TabularMDP, actions: np.ndarray) -> np.ndarray:
    """(S, A) expected visits of a deterministic time-dependent policy ``actions`` (H, S)."""
    dist, visits = mdp.init.copy(), np.zeros((N_STATES, N_ACTIONS))
    for t in range(mdp.horizon):
        step = np.zeros((N_STATES, N_ACTIONS))
        step[np.arange(N_STATES), actions[t]] = dist
        visits += step
        dist = np.einsum("sa,sat->t", step, mdp.P)
    return visits


def make_gym_env(reward: str = "state-entered", horizon: int = PAPER_H + 1):
    from pbrl_bench import MDPGymEnv

    return MDPGymEnv(star_mdp(reward, horizon))


class StarMDP(MDPEnvironment):
    horizon = HORIZONS["H+1"]
    r_max = 10.0
    feature_dim = N_STATES
    gym_id = GYM_ID
    dataset_variants = ("paper", "size-*", "mix-*")
    trial_memory_mb = 600  # peak RSS of one trial, benchmarks/trial_memory.py
    defaults = EnvironmentDefaults(transition_model="linear", labeller="bradley-terry", learner="tabular-dp",
                                   reward_model="linear")
    readings = {**MDPEnvironment.readings, "reward": ("state-entered", "decision-state"),
                "horizon": tuple(HORIZONS)}
    readings_before = {"reward": "decision-state"}
    feature_of = "next-state"  # of the default reading; decision-state rewards: "state-action"

    def build_mdp(self) -> TabularMDP:
        return star_mdp(self.reading("reward"), self.horizon)

    def _readings_changed(self) -> None:
        super()._readings_changed()
        self.feature_of = "next-state" if self.reading("reward") == "state-entered" else "state-action"
        self.horizon = HORIZONS[self.reading("horizon")]

    def dataset_tag(self, variant: str) -> str:
        """``mix-Q`` datasets follow the optimal policy, which depends on the reward reading; every
        dataset's episodes have the horizon's length (named where it is not the default)."""
        tags = [self.reading("reward")] if variant.startswith("mix-") else []
        tags += [f"h{self.horizon}"] if self.reading("horizon") != "H+1" else []
        return "-".join(tags)

    def make(self):
        return gym.make(self.gym_id, reward=self.reading("reward"), horizon=self.horizon)

    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(..., S) one-hot of the state the reward is paid on (entered, or decided in)."""
        paid = next_obs if self.feature_of == "next-state" else obs
        return np.eye(N_STATES, dtype=np.float32)[np.asarray(paid, dtype=int)]

    def render_trajectory(self, observations: np.ndarray, actions: np.ndarray) -> str:
        """The states visited, in order, each coloured by its reward (the legend says which)."""
        colours = {10.0: "#8fd18f", 6.0: "#cdeccd", -1.0: "#f6d0d0", 0.0: "#eee"}
        states = [int(s) for s in observations]
        legend = ", ".join(f"s{s} {r:+g}" for s, r in enumerate(STATE_REWARD) if r)
        steps = " ".join(f"a{int(a)}" for a in actions)
        return (state_chips([f"s{s}" for s in states], [colours[float(STATE_REWARD[s])] for s in states])
                + f"<p class=note>actions: {steps or '(none)'}; reward per state: {legend}, else 0</p>")

    def _optimal_actions(self) -> np.ndarray:
        mdp = self.tabular_mdp()
        return backward_induction(mdp.P, mdp.expected_reward(), mdp.horizon)[0]

    def _mix_fraction(self, variant: str) -> float:
        try:
            q = float(variant.removeprefix("mix-"))
        except ValueError:
            q = -1.0
        if not 0.0 <= q <= 1.0:
            raise PbrlBenchError(f"star-mdp dataset {variant!r}: expected mix-Q with 0 ≤ Q ≤ 1")
        return q

    def behaviour(self, variant: str):
        if variant == "paper":
            return paper_behaviour, 40
        if variant.startswith("mix-"):
            q, optimal = self._mix_fraction(variant), self._optimal_actions()
            episode = {"optimal": False}

            def mixture(observations: list[int], t: int, rng: np.random.Generator) -> int:
                if t == 0:
                    episode["optimal"] = bool(rng.random() < q)
                if episode["optimal"]:
                    return int(optimal[t, observations[-1]])
                return paper_behaviour(observations, t, rng)

            return mixture, 40
        size = variant.removeprefix("size-")
        if not size.isdigit() or int(size) < 1:
            raise PbrlBenchError(f"star-mdp dataset {variant!r}: expected size-N with N ≥ 1 episodes")
        return paper_behaviour, int(size)

    def dataset_coordinate(self, variant: str) -> tuple[str, float] | None:
        """The x-axis of the Fig. 3 sweeps: episodes (``size-N``) or density ratio (``mix-Q``)."""
        if variant.startswith("size-"):
            return "offline episodes", float(variant.removeprefix("size-"))
        if not variant.startswith("mix-"):
            return None
        q, mdp = self._mix_fraction(variant), self.tabular_mdp()
        optimal = policy_occupancy(mdp, self._optimal_actions())
        behaviour = q * optimal + (1 - q) * paper_occupancy(mdp)
        covered = optimal > 0
        with np.errstate(divide="ignore"):
            return "density-ratio coefficient", float((optimal[covered] / behaviour[covered]).max())


register_gym(GYM_ID, "pbrl_bench_plugins.environments.star_mdp:make_gym_env")
