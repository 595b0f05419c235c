"""HalfCheetah: the numpy behaviour actor, the committed policies, the datasets and the contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pbrl_bench import PbrlBenchError
from pbrl_bench_plugins.environments.halfcheetah.actor import SquashedGaussianActor, episode_returns, policy_record
from pbrl_bench_plugins.environments.halfcheetah.environment import POLICY_DIR, HalfCheetah, behaviour_actor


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


def test_training_resumes_from_its_last_checkpoint(sbx_model, tmp_path, monkeypatch):
    import gymnasium as gym

    from pbrl_bench_plugins.environments.halfcheetah import train

    monkeypatch.setattr(train, "EVAL_EPISODES", 2)
    train.run(tmp_path, total=600, every=300, seed=0)
    train.run(tmp_path, total=900, every=300, seed=0)  # a second start resumes at 600
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["num_timesteps"] == 900 and state["model"] == "model_0000900.zip"
    assert [p.name for p in tmp_path.glob("model_*.zip")] == ["model_0000900.zip"]
    assert state["buffer_chunks"] == ["buffer_0000000_0000300.npz", "buffer_0000300_0000600.npz",
                                      "buffer_0000600_0000900.npz"]
    model, _ = train.resume(tmp_path, gym.make("HalfCheetah-v5"), 0, 900)
    buffer = model.replay_buffer
    assert model.num_timesteps == buffer.pos == 900
    obs, next_obs = buffer.observations[:900, 0], buffer.next_observations[:900, 0]
    np.testing.assert_array_equal(obs[1:600], next_obs[:599])  # one episode across two checkpoints
    assert not np.array_equal(obs[600], next_obs[599])  # the resumed run reset the env
    np.testing.assert_array_equal(obs[601:899], next_obs[600:898])
    record = json.loads((tmp_path / "snapshots" / "step_0000900.json").read_text())
    assert record["training_steps"] == 900 and record["episodes"] == 2


@pytest.fixture(scope="module")
def small():
    """The registered environment with 2000-step datasets (two episodes per behaviour policy)."""
    env = HalfCheetah(dataset_steps=2000)
    env.name = "halfcheetah"
    return env


@pytest.fixture(scope="module")
def random_episodes(small):
    return small.generate_episodes("random", seed=0)


def test_random_dataset_is_deterministic_for_a_seed(small, random_episodes):
    again = small.generate_episodes("random", seed=0)
    other = small.generate_episodes("random", seed=1)
    assert len(random_episodes) == 2
    for a, b in zip(random_episodes, again):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(a.infos["qpos"], b.infos["qpos"])
    assert not np.array_equal(random_episodes[0].observations, other[0].observations)
    actions = np.concatenate([ep.actions for ep in random_episodes])
    assert actions.shape == (2000, 6) and actions.dtype == np.float32
    assert actions.min() >= -1 and actions.max() <= 1 and actions.std() > 0.5  # uniform on [-1, 1]: 0.58


def test_episode_infos_put_any_step_back_into_the_simulator(small, random_episodes):
    episode = random_episodes[1]
    qpos, qvel = episode.infos["qpos"], episode.infos["qvel"]
    assert qpos.shape == qvel.shape == (1001, 9)
    np.testing.assert_array_equal(np.concatenate([qpos[:, 1:], qvel], axis=1), episode.observations)
    env = small.make()
    env.reset(seed=0)
    t = 500  # re-simulate a 50-step segment from its recorded state
    env.unwrapped.set_state(qpos[t], qvel[t])
    replay = [env.step(a)[0] for a in episode.actions[t:t + 50]]
    np.testing.assert_allclose(replay, episode.observations[t + 1:t + 51], atol=1e-8)


def test_datasets_are_minari_datasets_read_back_without_rewards(small, random_episodes):
    from pbrl_bench.experiment.datasets import ensure_dataset, load_offline

    stored = ensure_dataset(small, "random", 0)
    assert stored.total_episodes == 2 and stored.total_steps == 2000
    first = next(stored.iterate_episodes())
    np.testing.assert_array_equal(first.observations, random_episodes[0].observations)
    np.testing.assert_array_equal(first.infos["qvel"], random_episodes[0].infos["qvel"])
    data = load_offline(small, "random", 0)
    assert data.observations.shape == (2, 1001, 17) and data.actions.shape == (2, 1000, 6)
    assert not hasattr(data, "rewards")


def test_an_unknown_variant_is_one_line(small):
    from pbrl_bench.experiment.datasets import ensure_dataset

    with pytest.raises(PbrlBenchError, match="unknown dataset 'expert' for environment 'halfcheetah'; allowed: "
                                             "random, medium, medium-expert$"):
        ensure_dataset(small, "expert", 0)


def test_reward_from_observations_tracks_the_simulators(small, random_episodes):
    """The simulator pays the x displacement, which observations omit: on 50-step segments the
    error of the velocity-based reward stays a few percent of the segment's return."""
    errors, sizes = [], []
    for episode in random_episodes:
        obs, actions = episode.observations, episode.actions
        approx = small.reward(obs[:-1], actions, obs[1:])
        for t in range(0, 1000, 50):
            errors.append(abs(approx[t:t + 50].sum() - episode.rewards[t:t + 50].sum()))
            sizes.append(abs(episode.rewards[t:t + 50].sum()))
    assert np.mean(errors) < 0.05 * np.mean(sizes)


def test_no_step_is_terminal_and_feasibility_is_the_action_box(small, random_episodes):
    obs, actions = random_episodes[0].observations, random_episodes[0].actions
    assert not small.terminal(obs[:-1], actions, obs[1:]).any()
    assert small.feasible(obs[:-1], actions, obs[1:]).all()
    bad_action, bad_obs = actions.copy(), obs.copy()
    bad_action[3, 2] = 1.5
    bad_obs[8, 0] = np.nan
    assert np.flatnonzero(~small.feasible(obs[:-1], bad_action, obs[1:])).tolist() == [3]
    assert np.flatnonzero(~small.feasible(bad_obs[:-1], actions, bad_obs[1:])).tolist() == [7, 8]


def test_features_are_obs_action_next_obs(small, random_episodes):
    obs, actions = random_episodes[0].observations, random_episodes[0].actions
    features = small.features(obs[:-1], actions, obs[1:])
    assert features.shape == (1000, small.feature_dim) and features.dtype == np.float32
    np.testing.assert_allclose(features[:, 17:23], actions)
    np.testing.assert_allclose(features[:, 23:], obs[1:], rtol=1e-6)


COMMITTED = sorted(path.stem for path in POLICY_DIR.glob("*.npz"))
D4RL_RANDOM, D4RL_EXPERT = -280.178953, 12135.0


@pytest.mark.parametrize("name", COMMITTED)
def test_committed_policy_returns_are_what_their_records_say(name):
    record = policy_record(POLICY_DIR / f"{name}.npz")
    assert record["name"] == name and record["episodes"] >= 10
    returns = episode_returns(behaviour_actor(name), record["episodes"], record["eval_seed"], stochastic=True)
    # Rounding differences between CPUs (OpenBLAS picks its kernels per CPU) grow chaotically in
    # the physics, so the same episodes differ between machines: within 4 standard errors here.
    stderr = record["return_std"] / np.sqrt(record["episodes"])
    assert abs(returns.mean() - record["return_mean"]) < 4 * stderr


def test_medium_is_a_clearly_lower_level_than_expert():
    """Medium's D4RL-normalised score (D4RL's own medium policy: about 40) is near a third, our
    expert's is at least 88 (a return of 10,645), and its return is at least 1.5 times medium's,
    so medium-expert mixes two levels."""
    medium = policy_record(POLICY_DIR / "medium.npz")["return_mean"]
    expert = policy_record(POLICY_DIR / "expert.npz")["return_mean"]
    d4rl = lambda ret: 100 * (ret - D4RL_RANDOM) / (D4RL_EXPERT - D4RL_RANDOM)  # noqa: E731
    assert 25 <= d4rl(medium) <= 45
    assert d4rl(expert) >= 88 and expert >= 10_500
    assert expert >= 1.5 * medium


def test_medium_expert_is_medium_then_expert_episodes():
    env = HalfCheetah(dataset_steps=1000)
    medium, mixed = env.generate_episodes("medium", seed=3), env.generate_episodes("medium-expert", seed=3)
    assert len(medium) == 1 and len(mixed) == 2
    np.testing.assert_array_equal(mixed[0].observations, medium[0].observations)
    np.testing.assert_array_equal(mixed[0].actions, medium[0].actions)
    expert_actions = behaviour_actor("expert").gaussian(mixed[1].observations[:-1])[0]
    medium_actions = behaviour_actor("medium").gaussian(mixed[1].observations[:-1])[0]
    taken = np.arctanh(np.clip(mixed[1].actions, -1 + 1e-6, 1 - 1e-6))  # pre-tanh samples
    assert np.abs(taken - expert_actions).mean() < np.abs(taken - medium_actions).mean()
