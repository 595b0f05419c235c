"""``filtered-bc``: it clones the episodes the objective ranks best (and a random share when the
objective ranks nothing), warm-starts from a copy of its last actor, refuses bad parameters, other
models and too few kept steps in one line, and runs a HalfCheetah trial and its references."""

from __future__ import annotations

import functools
import pickle

import gymnasium as gym
import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import Objective, PbrlBenchError, Policy
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench.experiment.families import model_spec
from pbrl_bench.testing import toy
from pbrl_bench.testing.chain.environment import ChainEnvironment
from pbrl_bench.trial.loop import _true_reward
from pbrl_bench_plugins.environments.halfcheetah.environment import HalfCheetah
from pbrl_bench_plugins.learners.filtered_bc import best_episodes

FilteredBC = pbrl_bench.learners()["filtered-bc"]
SMALL = dict(hidden=(32, 32), batch_size=64, lr=1e-3)
STATES = np.linspace(-1, 1, 9)[:, None]


class EpisodeActions:
    """A ``BoxModel`` of 1-D observations in [−1, 1] and 1-D actions in [−1, 1]: 100 episodes of 20
    steps, each acting one constant drawn from {−0.5, 0.2, 0.5}; the objective pays the action, so the
    best tenth of the episodes all act +0.5 (cloning every episode gives their mean, about 0.07)."""

    horizon = 20
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, episodes: int = 100, pay: float = 1.0, offset: float = 0.0):
        rng = np.random.default_rng(0)
        self.episodes = np.repeat(np.arange(episodes), 20)
        per_episode = rng.choice([-0.5, 0.2, 0.5], size=episodes)
        self.actions = per_episode[self.episodes][:, None].astype(np.float32)
        self.obs = rng.uniform(-1, 1, (len(self.episodes), 1))
        self.nxt = rng.uniform(-1, 1, (len(self.episodes), 1))
        self.pay, self.offset = pay, offset

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.zeros(len(obs))

    def objective(self, rewards=None, member=None, lambda_R=0.0, transition_coef=0.0, base=None) -> Objective:
        return Objective(fn=lambda o, a, n, t: self.pay * np.asarray(a, float)[:, 0] + self.offset)

    def simulate(self, policy, n, rng, horizon=None):
        raise NotImplementedError

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.obs[rng.integers(len(self.obs), size=n)]

    branch_states = start_states

    def data_transitions(self, n, rng):
        rows = np.arange(len(self.obs)) if n is None else rng.integers(len(self.obs), size=n)
        return self.obs[rows], self.actions[rows], self.nxt[rows]

    def data_episodes(self):
        return self.episodes

    def step(self, obs, actions, rng):
        return rng.uniform(-1, 1, np.shape(obs)), np.zeros(len(obs), bool)


def mean_action(policy: Policy) -> float:
    return float(policy.act(STATES, 0, np.random.default_rng(0)).mean())


def test_the_best_episodes_are_kept_and_ties_are_drawn():
    rng = np.random.default_rng(0)
    assert best_episodes(np.array([3.0, 9.0, 1.0, 7.0]), 0.5, rng).tolist() == [1, 3]
    assert best_episodes(np.array([3.0, 9.0, 1.0, 7.0]), 0.01, rng).tolist() == [1]  # at least one
    draws = {tuple(best_episodes(np.zeros(10), 0.3, np.random.default_rng(seed))) for seed in range(5)}
    assert len(draws) > 1 and all(len(d) == 3 for d in draws)  # a flat ranking keeps a random share


def test_it_clones_the_best_episodes_not_all_of_them():
    model = EpisodeActions()
    best = FilteredBC(steps=600, **SMALL).optimize(model, model.objective(), seed=0)
    assert mean_action(best) > 0.45
    everything = FilteredBC(steps=600, fraction=1.0, **SMALL).optimize(model, model.objective(), seed=0)
    assert abs(mean_action(everything) - model.actions.mean()) < 0.1
    flat = EpisodeActions(pay=0.0)  # ranks nothing: a random tenth, mostly not the +0.5 episodes
    assert mean_action(FilteredBC(steps=600, **SMALL).optimize(flat, flat.objective(), seed=0)) < 0.45
    negative = EpisodeActions(pay=-1.0, offset=-1.0)  # every return below 0 (the best: the −0.5 episodes),
    # and episode ids with gaps: only the data's episodes are ranked, not the ids between them
    negative.episodes = negative.episodes * 3 + 7
    assert mean_action(FilteredBC(steps=600, **SMALL).optimize(negative, negative.objective(), seed=0)) < -0.45


def test_a_warm_start_continues_a_copy_and_a_pickled_policy_acts_alike():
    model = EpisodeActions()
    learner = FilteredBC(steps=200, warm_steps=50, **SMALL)
    first = learner.optimize(model, model.objective(), seed=0)
    before = mean_action(first)
    second = learner.optimize(model, model.objective(), warm_start=first, seed=1)
    assert mean_action(first) == before and second.actor.net is not first.actor.net
    assert second.cloner.optimiser.state_dict()["state"][0]["step"] == 250  # 200 fresh + 50 warm
    copy = pickle.loads(pickle.dumps(second))
    assert copy.cloner is None and mean_action(copy) == mean_action(second)
    again = learner.optimize(model, model.objective(), warm_start=copy, seed=0)
    assert again.cloner.optimiser.state_dict()["state"][0]["step"] == 200  # nothing to continue: fresh
    a, b = (FilteredBC(steps=100, **SMALL).optimize(model, model.objective(), seed=3) for _ in range(2))
    assert mean_action(a) == mean_action(b)


def test_bad_input_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"fraction must be a number in \(0, 1\]"):
        FilteredBC(fraction=0.0)
    chain = ChainEnvironment()
    data = episodes_to_trajectories(chain.generate_episodes("paper", seed=0), chain.horizon)
    table = toy.CountsFamily().fit(data, model_spec(chain), seed=0)
    with pytest.raises(PbrlBenchError, match="^learner 'filtered-bc' accepts BoxModel; got EnumerableTableModel"):
        FilteredBC().optimize(table, table.objective(transition_coef=-0.5, base=_true_reward(chain)))
    model = EpisodeActions()
    with pytest.raises(PbrlBenchError) as info:
        FilteredBC(batch_size=256).optimize(model, model.objective())  # a tenth: 10 episodes, 200 steps
    assert str(info.value) == "learner 'filtered-bc': the kept episodes have 200 steps, fewer than batch_size 256"


def test_a_halfcheetah_trial_and_its_references_run_with_it():
    tiny = {"environment": functools.partial(HalfCheetah, dataset_steps=4000),
            "model": functools.partial(pbrl_bench.model_families()["gaussian"], hidden=(32, 32), steps=50,
                                       refit_steps=5)}
    base = {"env": "halfcheetah", "dataset": "random", "seed": 0, "learner": "filtered-bc",
            "learner_params": {"steps": 50, "warm_steps": 10, "hidden": [32, 32], "fraction": 0.5}}
    refs = pbrl_bench.run_trial({**base, "strategy": "references", "kind": "references", "budget": 1},
                                plugins=tiny).set_index("strategy")
    assert {"pi-star-offline", "pessimism-only", "zero-reward"} <= set(refs.index)
    assert set(refs["learner"]) == {"filtered-bc"}
    curve = pbrl_bench.run_trial({**base, "strategy": "oprl-uniform", "budget": 2, "batch_size": 1},
                                 plugins=tiny)
    assert curve["n_prefs"].tolist() == [0, 1, 2] and np.isfinite(curve["score"]).all()


def test_a_policy_crosses_as_arrays():
    model = EpisodeActions()
    learner = FilteredBC(steps=50, **SMALL)
    policy = learner.optimize(model, model.objective(), seed=0)
    header, arrays = learner.policy_arrays(policy)
    again = learner.policy_from_arrays(header, arrays, model)
    assert header == {"kind": "filtered-bc"} and again.cloner is None
    assert np.array_equal(again.act(STATES, 0, None), policy.act(STATES, 0, None))
    with pytest.raises(ValueError, match="not a filtered-bc policy"):
        learner.policy_from_arrays({"kind": "td3-bc"}, arrays, model)
