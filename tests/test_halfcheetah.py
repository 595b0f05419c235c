"""HalfCheetah: the numpy behaviour actor, the committed policies, the datasets and the contract."""

from __future__ import annotations

import numpy as np
import pytest

from pbrl_bench_plugins.environments.halfcheetah.actor import SquashedGaussianActor


@pytest.fixture(scope="module")
def sbx_model():
    """A fresh sbx SAC model on HalfCheetah-v5 (random initial weights)."""
    pytest.importorskip("sbx")
    import gymnasium as gym
    from sbx import SAC

    return SAC("MlpPolicy", gym.make("HalfCheetah-v5"), seed=0)


def test_numpy_actor_reproduces_the_jax_actor(sbx_model, tmp_path):
    from pbrl_bench_plugins.environments.halfcheetah.train import actor_of

    obs = np.random.default_rng(0).normal(0, 3, (64, 17)).astype(np.float32)
    actor_of(sbx_model).save(tmp_path / "actor.npz")
    actor = SquashedGaussianActor.load(tmp_path / "actor.npz")
    expected, _ = sbx_model.predict(obs, deterministic=True)
    np.testing.assert_allclose(actor.act(obs), expected, atol=1e-5)
    dist = sbx_model.policy.actor_state.apply_fn(sbx_model.policy.actor_state.params, obs).distribution
    mean, log_std = actor.gaussian(obs)
    np.testing.assert_allclose(mean, np.asarray(dist.mean()), atol=1e-5)
    np.testing.assert_allclose(np.exp(log_std), np.asarray(dist.stddev()), rtol=1e-5)
