"""Star MDP (paper Appendix D, Fig. 7): 5 states, 4 actions, 4 decisions.

Arrows succeed w.p. 0.9 (else the state stays); every other (state, action)
keeps the state. ``R(s, a) = R(s)`` with ``R(s4)=10, R(s2)=6, R(s3)=-1``.
Reading: the paper's ``H=3`` with ``τ = (s0, a0, …, s3, a3)`` is 4 decisions.

Datasets:
    ``paper``: 40 episodes of the behaviour that covers only (s0, s1, s3) and
        (s3, s1, s2): a0 at s0; a3 at s1 until s3 was visited this episode, then
        a0; a2 at s3; a0 elsewhere. s4 is never seen, (s1, a2) never tried.
    ``size-N``: the same behaviour for N episodes (paper Fig. 3a).
"""

from __future__ import annotations

import numpy as np

from pbrl_bench import PbrlBenchError
from pbrl_bench.tabular import TabularMDP
from pbrl_bench.tabular_env import TabularEnvironment, register_gym

N_STATES, N_ACTIONS = 5, 4
ARROWS = {(0, 0): 1, (1, 1): 0, (1, 0): 2, (2, 1): 1, (1, 3): 3, (3, 2): 1, (1, 2): 4, (4, 3): 1}
STATE_REWARD = np.array([0.0, 0.0, 6.0, -1.0, 10.0])
SUCCESS = 0.9
GYM_ID = "pbrl_bench/StarMDP-v0"


def star_mdp() -> TabularMDP:
    P = np.zeros((N_STATES, N_ACTIONS, N_STATES))
    for s in range(N_STATES):
        for a in range(N_ACTIONS):
            if (s, a) in ARROWS:
                P[s, a, ARROWS[s, a]] = SUCCESS
                P[s, a, s] = 1 - SUCCESS
            else:
                P[s, a, s] = 1.0
    R = np.repeat(STATE_REWARD[:, None], N_ACTIONS, axis=1)
    init = np.eye(N_STATES)[0]
    return TabularMDP(P, R, init, StarMDP.horizon)


def paper_behaviour(observations: list[int], t: int, rng: np.random.Generator) -> int:
    s = observations[-1]
    if s == 0:
        return 0
    if s == 1:
        return 0 if 3 in observations else 3
    if s == 3:
        return 2
    return 0


def make_gym_env():
    from pbrl_bench.tabular import TabularEnv

    return TabularEnv(star_mdp())


class StarMDP(TabularEnvironment):
    name = "star-mdp"
    horizon = 4
    r_max = 10.0
    feature_dim = N_STATES
    gym_id = GYM_ID
    dataset_variants = ("paper", "size-*")
    defaults = {
        "batch_size": 4, "lambda_T": 0.5, "lambda_R": 0.1,
        "transition_model": "linear", "reward_model": "linear",
    }

    def build_mdp(self) -> TabularMDP:
        return star_mdp()

    def behaviour(self, variant: str):
        if variant == "paper":
            return paper_behaviour, 40
        size = variant.removeprefix("size-")
        if not size.isdigit() or int(size) < 1:
            raise PbrlBenchError(f"star-mdp dataset {variant!r}: expected size-N with N ≥ 1 episodes")
        return paper_behaviour, int(size)


register_gym(GYM_ID, "pbrl_bench_plugins.environments.star_mdp:make_gym_env")
