"""``sb3-sac`` in a learned HalfCheetah model: it refuses other models in one line, improves the true
return when paid the true reward, warm-starts, and a short trial with it is reproducible."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import PbrlBenchError, UniformRandomPolicy
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench.experiment.evaluation import evaluate
from pbrl_bench.experiment.families import model_spec
from pbrl_bench.testing import toy
from pbrl_bench.testing.chain.environment import ChainEnvironment
from pbrl_bench.trial.loop import _true_reward
from pbrl_bench_plugins.environments.halfcheetah.environment import HalfCheetah

SAC = pbrl_bench.learners()["sb3-sac"]
GAUSSIAN = pbrl_bench.model_families()["gaussian"]


def small_env(steps: int = 2000) -> HalfCheetah:
    env = HalfCheetah(dataset_steps=steps)
    env.name = "halfcheetah"
    return env


def fitted(env: HalfCheetah, **params):
    data = episodes_to_trajectories(env.generate_episodes("random", 0), env.horizon)
    return GAUSSIAN(**params).fit(data, model_spec(env), seed=0)


def test_a_model_without_box_observations_is_refused_in_one_line():
    chain = ChainEnvironment()
    data = episodes_to_trajectories(chain.generate_episodes("paper", seed=0), chain.horizon)
    model = toy.CountsFamily().fit(data, model_spec(chain), seed=0)
    with pytest.raises(PbrlBenchError) as info:
        SAC().optimize(model, model.objective(transition_coef=-0.5, base=_true_reward(chain)))
    message = str(info.value)
    assert message.startswith("learner 'sb3-sac' accepts BoxModel; got") and "\n" not in message


def test_a_warm_start_continues_the_previous_agent():
    env = small_env()
    model = fitted(env, hidden=(32, 32), steps=50)
    learner = SAC(steps=300, warm_steps=100, n_envs=20)
    objective = model.objective(base=_true_reward(env), transition_coef=-1.0)
    first = learner.optimize(model, objective, seed=0)
    second = learner.optimize(model, objective, warm_start=first, seed=1)
    assert second.agent is first.agent and second.agent.num_timesteps == 100
    actions = second.act(model.start_states(4, np.random.default_rng(0)), 0, np.random.default_rng(0))
    assert actions.shape == (4, 6) and np.abs(actions).max() <= 1


def test_real_ratio_mixes_the_datas_own_transitions_into_each_batch():
    """MOPO's share: with ``real_ratio`` 0.25, a quarter of each SAC batch is data transitions paid by
    the round's objective; a warm start pays them by its own round's objective."""
    env = small_env()
    model = fitted(env, hidden=(32, 32), steps=50)
    learner = SAC(steps=300, warm_steps=100, n_envs=20, real_ratio=0.25, real_transitions=500,
                  batch_size=64)
    objective = model.objective(base=_true_reward(env), transition_coef=-1.0)
    first = learner.optimize(model, objective, seed=0)
    buffer = first.agent.replay_buffer
    batch = buffer.sample(64)
    assert len(batch.observations) == 64
    real_obs, real_actions, real_next = (x.numpy() for x in batch[:3])
    data = [x.astype(np.float32) for x in model.data_transitions(500, np.random.default_rng(0))]
    tail = slice(48, 64)  # the last 16 = 0.25 · 64 rows are the data's
    rows = [np.flatnonzero((data[0] == o).all(axis=1))[0] for o in real_obs[tail]]
    np.testing.assert_array_equal(real_actions[tail], data[1][rows])
    np.testing.assert_array_equal(real_next[tail], data[2][rows])
    paid = objective.fn(data[0][rows], data[1][rows], data[2][rows], np.zeros(16, int))
    np.testing.assert_allclose(batch.rewards.numpy()[tail, 0], paid, rtol=1e-5)
    assert not any((data[2] == n).all(axis=1).any() for n in real_next[:48])  # stepped by T_hat
    other = model.objective(base=_true_reward(env), transition_coef=-5.0)
    learner.optimize(model, other, warm_start=first, seed=0)
    again = buffer.sample(64)
    obs, actions, nxt = (x.numpy()[tail] for x in again[:3])
    np.testing.assert_allclose(again.rewards.numpy()[tail, 0],
                               other.fn(obs, actions, nxt, np.zeros(16, int)), rtol=1e-5)
    with pytest.raises(ValueError, match="real_ratio"):
        SAC(real_ratio=1.0)


@pytest.mark.heavy
def test_sac_in_the_learned_model_improves_the_true_return():
    """Paid the true reward − u_T in a model of 20 random episodes, 3,000 SAC steps beat the random
    policy's true return (about −300 here) by far. They do not yet run forward: measured −25 (λ_T
    = 0) and −16 (λ_T = 1, medium data, 5,000 steps), against about −1 for the untrained agent's
    mean action, which stands still (docs/environments.md)."""
    env = small_env(20_000)
    model = fitted(env, hidden=(200, 200, 200), steps=1500)
    objective = model.objective(base=_true_reward(env), transition_coef=-1.0)
    trained = SAC(steps=3000, n_envs=50).optimize(model, objective, seed=0)
    values = {name: evaluate(env, policy, np.random.default_rng(0), episodes=2).value
              for name, policy in [("trained", trained), ("random", UniformRandomPolicy(env.action_space))]}
    assert values["trained"] > values["random"] + 150, values


class SmallCheetah(HalfCheetah):
    """Small datasets and two evaluation episodes for the tests (the score is D4RL's)."""

    evaluation_episodes = 2

    def __init__(self):
        super().__init__(dataset_steps=2000)


def test_a_short_trial_is_reproducible_given_the_seed():
    config = {"env": "halfcheetah", "dataset": "random", "strategy": "oprl-uniform", "budget": 2,
              "batch_size": 2, "seed": 0, "learner_params": {"steps": 200, "warm_steps": 200, "n_envs": 20}}
    plugins = {"environment": SmallCheetah,
               "model": functools.partial(GAUSSIAN, hidden=(32, 32), steps=50, refit_steps=5)}
    first = pbrl_bench.run_trial(config, plugins=plugins)
    again = pbrl_bench.run_trial(config, plugins=plugins)
    other = pbrl_bench.run_trial({**config, "seed": 1}, plugins=plugins)
    assert first["n_prefs"].tolist() == [0, 2]
    np.testing.assert_array_equal(first["value"], again["value"])
    assert not np.array_equal(first["value"], other["value"])


def test_a_family_without_box_observations_is_refused_in_one_line():
    config = {"env": "halfcheetah", "dataset": "random", "strategy": "oprl-uniform", "budget": 1, "seed": 0,
              "transition_model": "counts"}
    with pytest.raises(PbrlBenchError) as info:
        pbrl_bench.run_trial(config, plugins={"environment": SmallCheetah})
    message = str(info.value)
    assert "transition_model 'counts' supports Discrete observations, not Box" in message
    assert "models for it: gaussian" in message and "\n" not in message
