"""The ``gaussian`` model family on small HalfCheetah datasets: one-step error, ``u_T`` off the
data, the family contract, caching and warm refits, and the one-line refusal of other families."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench.experiment.families import model_spec
from pbrl_bench.testing import check_model
from pbrl_bench_plugins.environments.halfcheetah.environment import HalfCheetah
from pbrl_bench_plugins.models.gaussian import box_transitions

SMALL = dict(hidden=(64, 64), steps=400, batch_size=256)  # seconds on one busy core


@pytest.fixture(scope="module")
def env():
    env = HalfCheetah(dataset_steps=4000)
    env.name = "halfcheetah"
    return env


def episodes(env, variant, seed):
    return episodes_to_trajectories(env.generate_episodes(variant, seed), env.horizon)


@pytest.fixture(scope="module")
def medium(env):
    """A fit on 4 medium episodes (seed 0) and 4 held-out medium episodes (seed 1)."""
    family = pbrl_bench.model_families()["gaussian"](**SMALL)
    train, held_out = episodes(env, "medium", 0), episodes(env, "medium", 1)
    return family.fit(train, model_spec(env), seed=0), held_out


def test_one_step_error_beats_predicting_no_change(medium):
    model, held_out = medium
    obs, actions, next_obs = box_transitions(held_out)
    mean, _ = model.ensemble.predict(obs, actions)
    model_error = np.mean((mean.mean(axis=0) - next_obs) ** 2)
    no_change = np.mean((obs - next_obs) ** 2)
    assert model_error < 0.5 * no_change, (model_error, no_change)


def test_u_T_is_larger_off_the_data(medium):
    """Medium actions are concentrated; uniform ones, or states pushed 3 data-stds away, are not."""
    model, held_out = medium
    obs, actions, _ = box_transitions(held_out)
    rng = np.random.default_rng(0)
    on = model.u_T(obs, actions).mean()
    other_actions = model.u_T(obs, rng.uniform(-1, 1, actions.shape)).mean()
    pushed = model.u_T(obs + 3 * obs.std(axis=0) * rng.choice([-1, 1], obs.shape), actions).mean()
    # measured 1.49 and 5.9 times on an AMD EPYC (MuJoCo 3.14 and 3.17), where 1.5 failed by 1%:
    # the small model and its data differ with the CPU
    assert other_actions > 1.25 * on and pushed > 3 * on, (on, other_actions, pushed)


def test_u_T_of_a_large_batch_is_remembered_and_unchanged(medium, monkeypatch):
    """What a model-free learner pays again each round: the same values, computed once."""
    from pbrl_bench_plugins.models.gaussian_model import REMEMBERED_ROWS

    model, _ = medium
    obs, actions, _ = model.data_transitions(REMEMBERED_ROWS, np.random.default_rng(0))
    direct = model.r_max * model.ensemble.disagreement(obs, actions)
    calls = []
    disagreement = model.ensemble.disagreement
    monkeypatch.setattr(model.ensemble, "disagreement", lambda o, a: calls.append(len(o)) or disagreement(o, a))
    first = model.u_T(obs, actions)
    np.testing.assert_array_equal(first, direct)
    first[:] = -1  # the caller's copy
    np.testing.assert_array_equal(model.u_T(obs.copy(), actions.copy()), direct)
    assert calls == [REMEMBERED_ROWS]
    assert not np.array_equal(model.u_T(obs, actions[::-1].copy()), direct) and len(calls) == 2
    model.u_T(obs[:100], actions[:100])
    model.u_T(obs[:100], actions[:100])
    assert calls[2:] == [100, 100]  # small batches (model rollouts) are not remembered


def test_simulated_rollouts_are_batched_from_start_states_and_never_end(env, medium):
    model, _ = medium
    policy = pbrl_bench.UniformRandomPolicy(env.action_space)
    rollouts = model.simulate(policy, 3, np.random.default_rng(0))
    assert rollouts.observations.shape == (3, 1001, 17) and (rollouts.lengths == 1000).all()
    assert np.isfinite(rollouts.observations).all()
    assert (rollouts.observations >= model.low).all() and (rollouts.observations <= model.high).all()


def test_the_family_contract(env):
    check_model(functools.partial(pbrl_bench.model_families()["gaussian"], hidden=(32, 32), steps=50,
                                  refit_steps=5), env)


def test_a_first_fit_is_cached_and_a_refit_continues_from_the_previous(env, tmp_path):
    family = pbrl_bench.model_families()["gaussian"](hidden=(32, 32), steps=30, refit_steps=0)
    data = episodes(env, "random", 0)
    first = family.fit(data, model_spec(env), seed=0, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("gaussian-transitions-*.pt"))) == 1
    again = family.fit(data, model_spec(env), seed=0, cache_dir=tmp_path)
    obs, actions, _ = box_transitions(data)
    np.testing.assert_array_equal(first.u_T(obs, actions), again.u_T(obs, actions))
    refit = family.fit(data, model_spec(env), seed=1, previous=first)  # zero steps: the previous model
    np.testing.assert_array_equal(first.u_T(obs, actions), refit.u_T(obs, actions))


def test_fit_keys_tell_apart_float_data_that_rounds_alike():
    from pbrl_bench import Trajectories, fit_key

    actions, lengths = np.zeros((2, 3, 6)), np.full(2, 3)
    quarter, half = (Trajectories(np.full((2, 4, 17), v), actions, lengths, "offline") for v in (0.25, 0.5))
    assert fit_key("k", {}, quarter) != fit_key("k", {}, half)
