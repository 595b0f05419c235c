"""The toy chain the contract checks run trials on (never registered): 4 states in a row.

Nothing else in :mod:`pbrl_bench.testing` imports this module at import time, so a sealed worker
can hold the toy learner while the seal forbids this environment module.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench.api.environment import EnvironmentDefaults
from pbrl_bench.api.tabular import TabularMDP
from pbrl_bench.mdp.environment import Behaviour, MDPEnvironment, register_gym
from pbrl_bench.mdp.tabular import MDPGymEnv
from pbrl_bench.testing import toy

CHAIN_STATES, CHAIN_ACTIONS, CHAIN_HORIZON = toy.CHAIN_STATES, toy.CHAIN_ACTIONS, toy.CHAIN_HORIZON
CHAIN_GYM_ID = "pbrl_bench/TestingChain-v0"


def chain_mdp() -> TabularMDP:
    """The chain's transitions (:func:`~pbrl_bench.testing.toy.chain_p`); the reward of a decision
    is its state's index (3 at the right end)."""
    R = np.repeat(np.arange(CHAIN_STATES, dtype=float)[:, None], CHAIN_ACTIONS, axis=1)
    return TabularMDP(toy.chain_p(), R, np.eye(CHAIN_STATES)[0], CHAIN_HORIZON)


def make_chain_gym_env() -> gym.Env:
    return MDPGymEnv(chain_mdp())


class ChainEnvironment(MDPEnvironment):
    """The toy chain; its ``paper`` dataset is 30 episodes of uniformly random actions."""

    name = toy.NAMES["environment"]
    horizon = CHAIN_HORIZON
    r_max = float(CHAIN_STATES - 1)
    feature_dim = CHAIN_STATES
    gym_id = CHAIN_GYM_ID
    defaults = EnvironmentDefaults(transition_model=toy.NAMES["model"], labeller=toy.NAMES["labeller"],
                                   learner=toy.NAMES["learner"])

    def build_mdp(self) -> TabularMDP:
        return chain_mdp()

    def behaviour(self, variant: str) -> tuple[Behaviour, int]:
        return (lambda observations, t, rng: int(rng.integers(CHAIN_ACTIONS))), 30


def toy_plugins(**overrides: Any) -> dict[str, Any]:
    """``{kind: factory}`` of the toy plugins for ``run_trial(plugins=...)``, with ``overrides``."""
    return {"environment": ChainEnvironment, "model": toy.CountsFamily, "labeller": toy.DeterministicLabeller,
            "learner": toy.ExactDP, **overrides}


register_gym(CHAIN_GYM_ID, "pbrl_bench.testing.chain.environment:make_chain_gym_env")
