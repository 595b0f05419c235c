"""``td3-bc``: it learns on a tiny problem (where plain cloning would not), refuses other models,
unbounded action spaces and too little data in one line, warm-starts from a copy of its last agent,
and its pickled policy acts alike."""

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

TD3BC = pbrl_bench.learners()["td3-bc"]


class TwoActionData:
    """A ``BoxModel`` of 1-D observations in [−1, 1] and 1-D actions in [−1, 1] whose data act
    −0.5 or +0.5 with equal odds; the objective pays the action, so the better one is +0.5 (their
    mean, 0, is what cloning alone gives)."""

    horizon = 5

    def __init__(self, n: int = 2000, action_space: gym.spaces.Box | None = None):
        rng = np.random.default_rng(0)
        self.obs = rng.uniform(-1, 1, (n, 1))
        self.actions = np.where(rng.random((n, 1)) < 0.5, -0.5, 0.5).astype(np.float32)
        self.nxt = rng.uniform(-1, 1, (n, 1))
        self.action_space = action_space or gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.zeros(len(obs))

    def objective(self, rewards=None, member=None, lambda_R=0.0, transition_coef=0.0, base=None) -> Objective:
        return Objective(fn=lambda o, a, n, t: np.asarray(a)[:, 0])

    def simulate(self, policy, n, rng, horizon=None):
        raise NotImplementedError

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.obs[rng.integers(len(self.obs), size=n)]

    branch_states = start_states

    def data_transitions(self, n, rng):
        rows = np.arange(len(self.obs)) if n is None else rng.integers(len(self.obs), size=n)
        return self.obs[rows], self.actions[rows], self.nxt[rows]

    def data_episodes(self):
        return np.arange(len(self.obs)) // 10

    def step(self, obs, actions, rng):
        return rng.uniform(-1, 1, np.shape(obs)), np.zeros(len(obs), bool)


SMALL = dict(hidden=(32, 32), batch_size=64, lr=1e-3)
STATES = np.linspace(-1, 1, 9)[:, None]


def mean_action(policy: Policy) -> float:
    return float(policy.act(STATES, 0, np.random.default_rng(0)).mean())


def test_the_q_term_picks_the_better_of_the_datas_actions():
    model = TwoActionData()
    learned = TD3BC(steps=1500, **SMALL).optimize(model, model.objective(), seed=0)
    assert mean_action(learned) > 0.4
    cloned = TD3BC(steps=1500, alpha=0.0, **SMALL).optimize(model, model.objective(), seed=0)
    assert abs(mean_action(cloned)) < 0.15  # α = 0: behaviour cloning, the data's mean action


def test_a_warm_start_continues_a_copy_of_the_previous_agent():
    model = TwoActionData()
    learner = TD3BC(steps=200, warm_steps=50, **SMALL)
    first = learner.optimize(model, model.objective(), seed=0)
    before = mean_action(first)
    second = learner.optimize(model, model.objective(), warm_start=first, seed=1)
    assert first.trainer.updates == 200 and second.trainer.updates == 250
    assert mean_action(first) == before  # the previous policy is left as it was
    assert second.trainer.actor is second.actor and second.actor.net is not first.actor.net
    optimised = {id(p) for group in second.trainer.critic_optimiser.param_groups for p in group["params"]}
    assert optimised == {id(p) for p in second.trainer.critic.parameters()}
    fresh = TD3BC(steps=200, warm_steps=50, **{**SMALL, "hidden": (16,)})
    assert fresh.optimize(model, model.objective(), warm_start=second, seed=1).trainer.updates == 200


def test_the_same_seed_gives_the_same_policy_and_a_pickled_policy_acts_alike():
    model = TwoActionData()
    a, b = (TD3BC(steps=100, **SMALL).optimize(model, model.objective(), seed=3) for _ in range(2))
    c = TD3BC(steps=100, **SMALL).optimize(model, model.objective(), seed=4)
    assert mean_action(a) == mean_action(b) != mean_action(c)
    copy = pickle.loads(pickle.dumps(a))
    assert copy.trainer is None and mean_action(copy) == mean_action(a)
    again = TD3BC(steps=10, warm_steps=5, **SMALL).optimize(model, model.objective(), warm_start=copy, seed=0)
    assert again.trainer.updates == 10  # a pickled policy has no critics to continue: a fresh start


def test_a_model_without_box_observations_is_refused_in_one_line():
    chain = ChainEnvironment()
    data = episodes_to_trajectories(chain.generate_episodes("paper", seed=0), chain.horizon)
    model = toy.CountsFamily().fit(data, model_spec(chain), seed=0)
    with pytest.raises(PbrlBenchError) as info:
        TD3BC().optimize(model, model.objective(transition_coef=-0.5, base=_true_reward(chain)))
    message = str(info.value)
    assert message.startswith("learner 'td3-bc' accepts BoxModel; got EnumerableTableModel")
    assert "\n" not in message


def test_an_unbounded_action_space_is_refused_in_one_line():
    model = TwoActionData(action_space=gym.spaces.Box(-np.inf, np.inf, (1,), np.float32))
    with pytest.raises(PbrlBenchError) as info:
        TD3BC(**SMALL).optimize(model, model.objective())
    message = str(info.value)
    assert message.startswith("learner 'td3-bc' acts in bounded Box action spaces; got Box(-inf, inf")
    assert "\n" not in message


def test_data_smaller_than_a_batch_is_refused_in_one_line():
    model = TwoActionData(n=40)
    with pytest.raises(PbrlBenchError) as info:
        TD3BC(**SMALL).optimize(model, model.objective())
    assert str(info.value) == "learner 'td3-bc': the model's data has 40 steps, fewer than batch_size 64"


def test_a_negative_alpha_is_refused():
    with pytest.raises(ValueError, match="alpha must be a number >= 0"):
        TD3BC(alpha=-1.0)


def test_a_halfcheetah_trial_and_its_references_run_with_it():
    """A two-query trial warm-starts its final role; the references trial adds the ``zero-reward``
    control beside ``pessimism-only`` (both evaluated by Monte Carlo in the true environment)."""
    tiny = {"environment": functools.partial(HalfCheetah, dataset_steps=2000),
            "model": functools.partial(pbrl_bench.model_families()["gaussian"], hidden=(32, 32), steps=50,
                                       refit_steps=5)}
    base = {"env": "halfcheetah", "dataset": "random", "seed": 0, "learner": "td3-bc",
            "learner_params": {"steps": 100, "warm_steps": 20, "hidden": [32, 32]}}
    refs = pbrl_bench.run_trial({**base, "strategy": "references", "kind": "references", "budget": 1},
                                plugins=tiny).set_index("strategy")
    assert {"pi-star-offline", "pessimism-only", "zero-reward"} <= set(refs.index)
    assert (refs.loc[["pi-star-offline", "pessimism-only", "zero-reward"], "stderr"] > 0).all()
    assert set(refs["learner"]) == {"td3-bc"}
    curve = pbrl_bench.run_trial({**base, "strategy": "oprl-uniform", "budget": 2, "batch_size": 1},
                                 plugins=tiny)
    assert curve["n_prefs"].tolist() == [0, 1, 2] and np.isfinite(curve["score"]).all()


def test_a_policy_crosses_as_arrays_and_bad_arrays_are_refused_in_one_line():
    model = TwoActionData()
    learner = TD3BC(steps=50, **SMALL)
    policy = learner.optimize(model, model.objective(), seed=0)
    header, arrays = learner.policy_arrays(policy)
    again = learner.policy_from_arrays(header, arrays, model)
    assert again.trainer is None and np.array_equal(again.act(STATES, 0, None), policy.act(STATES, 0, None))
    assert learner.policy_arrays(object()) is None
    for bad, says in (({**arrays, "w0": arrays["w0"][:, :3]}, "actor array 'w0' must be finite floats"),
                      ({**arrays, "mean": np.full(1, np.nan, np.float32)}, "actor array 'mean' must be finite"),
                      ({k: v for k, v in arrays.items() if k != "half"}, "an actor's arrays are")):
        with pytest.raises(ValueError, match=says) as info:
            learner.policy_from_arrays(header, bad, model)
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="not a td3-bc policy"):
        learner.policy_from_arrays({"kind": "sb3-sac"}, arrays, model)


def test_a_sealed_halfcheetah_trial_gives_the_unsealed_curve(tmp_path):
    """Sealed (the runner's default), the worker's td3-bc policies cross to the trusted process as arrays."""
    tiny = {"environment": functools.partial(HalfCheetah, dataset_steps=2000),
            "model": functools.partial(pbrl_bench.model_families()["gaussian"], hidden=(32, 32), steps=50,
                                       refit_steps=5)}
    config = {"env": "halfcheetah", "dataset": "random", "seed": 0, "learner": "td3-bc",
              "strategy": "oprl-uniform", "budget": 2, "batch_size": 1,
              "learner_params": {"steps": 60, "warm_steps": 20, "hidden": [32, 32]}}
    columns = ["n_prefs", "score", "value", "stderr"]
    plain = pbrl_bench.run_trial(config, plugins=tiny)
    sealed = pbrl_bench.run_trial(config, trial_dir=tmp_path, plugins=tiny, sealed=True)
    assert sealed[columns].equals(plain[columns])
