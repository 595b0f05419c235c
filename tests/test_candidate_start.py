"""``candidate_policies(..., start)`` and Sim-OPRL's and PbOP's ``candidate_start``: where a
member's first candidate policy starts (new parameters, or the final policy as last optimised)
and which learners may take it."""

from __future__ import annotations

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import PbrlBenchError, Policy, PolicyLearner, RewardEnsemble
from pbrl_bench.experiment.context import ContextParts, TrialContext
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
from pbrl_bench_plugins.models.tabular_model import EnsembleMeanModel

STAR = pbrl_bench.environments()["star-mdp"]


class Named(Policy):
    """A policy that only says which run made it."""

    def __init__(self, name: str):
        self.name = name

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        return np.zeros(len(obs), np.int64)


class Recording(PolicyLearner):
    """Names each policy by its run and records the warm start each run was given."""

    warm_start_kept = True

    def __init__(self):
        self.starts: list[str | None] = []

    def optimize(self, model, objective, warm_start=None, seed=0):
        self.starts.append(None if warm_start is None else warm_start.name)
        return Named(f"run {len(self.starts)}")


def context() -> tuple[TrialContext, Recording]:
    data = episodes_to_trajectories(STAR.generate_episodes("size-300", 0), STAR.horizon)
    ensemble = TabularTransitionEnsemble(5, 4, kind="counts", seed=0).fit(data)
    model = EnsembleMeanModel(ensemble, STAR.horizon, STAR.r_max, STAR.features, STAR.feature_of)
    learner = Recording()
    parts = ContextParts(data, model, RewardEnsemble(STAR.feature_dim, n_members=3, seed=0), learner,
                         STAR.features, 0.5, 0.0, np.random.default_rng(0))
    return TrialContext(parts), learner


@pytest.mark.parametrize("start, first_starts", [("fresh", [None] * 3), ("final", ["run 1"] * 3)])
def test_a_members_first_candidate_starts_as_asked_and_later_ones_continue_their_own(start, first_starts):
    ctx, learner = context()
    ctx.optimize(ctx.pessimistic_objective(), role="final")
    ctx.candidate_policies(-0.5, start=start)  # runs 2-4
    ctx.optimize(ctx.pessimistic_objective(), role="final")  # run 5
    ctx.candidate_policies(-0.5, start=start)  # runs 6-8
    assert learner.starts == [None, *first_starts, "run 1", "run 2", "run 3", "run 4"]


def test_without_a_final_policy_yet_the_candidates_start_fresh():
    ctx, learner = context()
    ctx.candidate_policies(-0.5, start="final")
    assert learner.starts == [None] * 3


@pytest.mark.parametrize("strategy", ["sim-oprl", "pbop"])
def test_a_learner_that_trains_its_warm_starts_in_place_is_refused_in_one_line(strategy):
    with pytest.raises(PbrlBenchError, match=r"^candidate start 'final' needs a learner that keeps its warm "
                                             r"starts \(warm_start_kept\); SB3PPO trains them in place$"):
        pbrl_bench.run_trial(dict(env="star-mdp", strategy=strategy, budget=2, learner="sb3-ppo",
                                  learner_params={"total_timesteps": 64},
                                  strategy_params={"candidate_start": "final"}))


def test_an_unknown_candidate_start_is_refused_in_one_line():
    with pytest.raises(PbrlBenchError, match="candidate_start must be one of fresh, final, got 'best'"):
        pbrl_bench.run_trial(dict(env="star-mdp", strategy="sim-oprl", budget=2,
                                  strategy_params={"candidate_start": "best"}))


def test_the_learners_say_whether_they_keep_their_warm_starts():
    kept = {name: learner.warm_start_kept for name, learner in pbrl_bench.learners().items()}
    assert kept == {"factored-dp": True, "sb3-ppo": False, "sb3-sac": False, "tabular-dp": True, "td3-bc": True,
                    "filtered-bc": True}
