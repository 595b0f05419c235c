"""MiniGrid-FourRooms: dynamics, pi-star, datasets, the factored model and its learners."""

from __future__ import annotations

import functools
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
import torch

import pbrl_bench
from pbrl_bench import PbrlBenchError, Trajectories
from pbrl_bench.experiment.datasets import ensure_dataset, load_offline
from pbrl_bench.experiment.evaluation import evaluate, reference_values
from pbrl_bench.trial.loop import run_trial
from pbrl_bench_plugins.environments import minigrid_fourrooms
from pbrl_bench_plugins.environments.minigrid_fourrooms import (
    EXPERT_EPISODES,
    NVEC,
    ShortestPathPolicy,
    free_cells,
    step_compact,
)
from pbrl_bench_plugins.models.factored import FactoredTransitionEnsemble, transitions_of
from pbrl_bench_plugins.models.factored_model import FactoredEnsembleModel, StateGrid

ENV = pbrl_bench.environments()["minigrid-fourrooms"]
LEARNERS = pbrl_bench.learners()


def true_step(env: gym.Env, state: np.ndarray, action: int) -> tuple[np.ndarray, bool]:
    """minigrid's own step from an arbitrary compact state (the goal stays where reset put it)."""
    inner = env.unwrapped
    inner.agent_pos, inner.agent_dir, inner.step_count = (int(state[0]), int(state[1])), int(state[2]), 0
    obs, _, terminated, _, _ = env.step(action)
    return np.asarray(obs), terminated


@pytest.fixture(scope="module")
def expert():
    return load_offline(ENV, "expert", 0)


def test_compact_dynamics_are_minigrids():
    env, rng = ENV.make_for_models(), np.random.default_rng(0)
    cells = np.argwhere(free_cells())
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        for _ in range(30):
            x, y = cells[rng.integers(len(cells))]
            if (x, y) == tuple(obs[3:]):
                continue
            state = np.array([x, y, rng.integers(4), *obs[3:]])
            action = int(rng.integers(3))
            expected, _ = true_step(env, state, action)
            np.testing.assert_array_equal(step_compact(state[None], np.array([action]), free_cells())[0], expected)


def bfs_steps(env: gym.Env, start: np.ndarray) -> int:
    """Fewest actions from ``start`` to the goal, by breadth-first search over minigrid's own steps."""
    seen = {tuple(start[:3])}
    queue = deque([(start, 0)])
    while queue:
        state, depth = queue.popleft()
        for action in range(3):
            nxt, done = true_step(env, state, action)
            if done:
                return depth + 1
            if tuple(nxt[:3]) not in seen:
                seen.add(tuple(nxt[:3]))
                queue.append((nxt, depth + 1))
    raise AssertionError("goal unreachable")


def test_pi_star_takes_a_shortest_path():
    search, play = ENV.make_for_models(), ENV.make_for_models()
    policy, rng = ShortestPathPolicy(), np.random.default_rng(0)
    for seed in range(15):
        start, _ = search.reset(seed=seed)
        shortest = bfs_steps(search, start)
        obs, _ = play.reset(seed=seed)
        for t in range(ENV.horizon):
            obs, reward, terminated, truncated, _ = play.step(int(policy.act(obs[None], t, rng)[0]))
            if terminated or truncated:
                break
        assert terminated and t + 1 == shortest, (seed, t + 1, shortest)
        assert reward == pytest.approx(1 - 0.9 * shortest / ENV.horizon)


def test_reference_values_have_small_standard_errors():
    refs = reference_values(ENV)
    assert refs.optimal > 0.8 and 0.0 <= refs.random < 0.1
    result = evaluate(ENV, ShortestPathPolicy(), np.random.default_rng(1))
    assert 100 * result.stderr / (refs.optimal - refs.random) < 2.0  # standard error under 2 score points
    assert refs.score(result.value) == pytest.approx(100, abs=3)


class NoisyShortestPath(ShortestPathPolicy):
    """pi-star, with a uniform action a third of the time: episodes that hit walls and end at the goal."""

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        best = super().act(obs, t, rng)
        return np.where(rng.random(len(best)) < 1 / 3, rng.integers(3, size=len(best)), best)


@pytest.mark.parametrize("policy", [ShortestPathPolicy(), NoisyShortestPath(), pbrl_bench.UniformRandomPolicy(
    ENV.action_space)], ids=["pi-star", "noisy", "uniform"])
def test_evaluation_stepped_at_once_is_minigrids_own_exactly(policy, monkeypatch):
    fast = evaluate(ENV, policy, np.random.default_rng(3), episodes=250)
    monkeypatch.setattr(type(ENV), "vector_step", lambda self: None)
    slow = evaluate(ENV, policy, np.random.default_rng(3), episodes=250)
    assert fast == slow and fast.value != 0.0


def test_expert_dataset(expert):
    dataset = ensure_dataset(ENV, "expert", 0)
    spaces = dataset.observation_space.spaces
    assert spaces["image"].shape == (7, 7, 3) and spaces["state"] == gym.spaces.MultiDiscrete(NVEC)
    assert dataset.action_space == gym.spaces.Discrete(3)
    assert dataset.total_episodes == len(expert) == EXPERT_EPISODES
    assert expert.observations.shape == (EXPERT_EPISODES, ENV.horizon + 1, 5)
    assert (1 <= expert.lengths).all() and (expert.lengths <= ENV.horizon).all()
    stored = [float(np.sum(e.rewards)) for e in dataset.iterate_episodes(range(20))]
    assert max(stored) > 0  # the dataset holds the true rewards ...
    assert not any("reward" in field for field in vars(expert))  # ... the harness's batch holds none


def test_d4rl_dataset_size(monkeypatch):
    """Episodes until the transitions reach the target (100,000 in the package; 5,000 here, as the
    rule holds for any target: building the whole dataset took 30 s of the tests)."""
    monkeypatch.setattr(minigrid_fourrooms, "D4RL_TRANSITIONS", 5_000)
    lengths = np.array([len(episode.actions) for episode in ENV.generate_episodes("d4rl", 0)])
    assert 5_000 <= lengths.sum() < 5_000 + ENV.horizon
    assert (lengths < ENV.horizon).mean() < 0.5  # it steers to random cells, not to the goal


def test_generation_is_deterministic_given_the_seed(monkeypatch):
    monkeypatch.setattr(minigrid_fourrooms, "EXPERT_EPISODES", 50)  # the rule holds for any length
    a, b, c = (ENV.generate_episodes("expert", seed) for seed in (3, 3, 4))
    assert len(a) == 50
    for key in ("image", "state"):
        assert all(np.array_equal(x.observations[key], y.observations[key]) for x, y in zip(a, b))
    assert not all(np.array_equal(x.observations["state"], y.observations["state"]) for x, y in zip(a, c))


OPTIONS = ENV.defaults.model_options


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("models")


@pytest.fixture(scope="module")
def fitted(expert, cache):
    return FactoredTransitionEnsemble(NVEC, 3, **OPTIONS, steps=1500, seed=0).fit(expert, cache_dir=cache)


def test_factored_model_predicts_held_out_transitions(fitted):
    accuracy = fitted.accuracy(load_offline(ENV, "expert", 1))
    assert accuracy["next_obs"] > 0.97 and accuracy["end"] > 0.9


def test_the_learned_model_ends_episodes_at_the_goal(fitted, expert):
    """On the data's goal-reaching transitions the model's end probability is near 1, and near 0
    elsewhere (the end network sees the state entered and the agent's offset from the goal)."""
    held_out = load_offline(ENV, "expert", 1)
    rate = fitted.accuracy(held_out)["end_rate"]
    obs, actions, next_obs, ends = transitions_of(held_out)
    _, end_p = fitted.predict(obs, actions)
    assert ends.sum() > 500
    assert rate > 0.9, f"mean end probability on goal-reaching transitions {rate:.3f}"
    assert end_p.mean(axis=0)[~ends].mean() < 0.02


def test_factored_fit_is_deterministic_and_cached(fitted, expert, cache):
    """Two fits of one seed are equal to the bit (short ones: the rule does not need 1500 steps),
    and asking again for the module's fit reads it back from the cache."""
    once, twice = (FactoredTransitionEnsemble(NVEC, 3, **OPTIONS, steps=100, seed=0).fit(expert) for _ in range(2))
    cached = FactoredTransitionEnsemble(NVEC, 3, **OPTIONS, steps=1500, seed=0).fit(expert, cache_dir=cache)
    assert len(list(cache.glob("*.pt"))) == 1
    for p, q in zip(once.params_, twice.params_):
        np.testing.assert_array_equal(p.numpy(), q.numpy())
    for p, r in zip(fitted.params_, cached.params_):
        np.testing.assert_array_equal(p.numpy(), r.numpy())


def test_predictions_sum_the_first_layer_as_a_fit_does(fitted, expert):
    """``predict`` (no gradient) sums first-layer rows with ``embedding_bag``; a fit gathers them.
    Both give the same numbers to the bit, on the shared (N, K) and the per-member (E, N, K) input."""
    obs = torch.as_tensor(expert.observations[:, :-1][expert.mask][:2000].astype(np.int64))
    acts = torch.as_tensor(expert.actions[expert.mask][:2000].astype(np.int64))
    inputs = [fitted._index(obs, [acts], fitted._move_offsets),
              fitted._index(obs[None].expand(fitted.n_members, -1, -1), [acts[None].expand(fitted.n_members, -1)],
                            fitted._move_offsets)]
    params = fitted.params_[: fitted._split]
    for index in inputs:
        with torch.no_grad():
            bagged = fitted._mlp(params, index)
        with torch.enable_grad():
            gathered = fitted._mlp(params, index)
        assert torch.equal(bagged, gathered)


def test_u_t_is_larger_off_the_data(fitted, expert):
    seen = expert.observations[:, :-1][expert.mask][:500]
    seen_actions = expert.actions[expert.mask][:500]
    u_seen = fitted.disagreement(seen, seen_actions)
    in_wall = seen.copy()
    walls = np.argwhere(~free_cells()[1:-1, 1:-1]) + 1  # interior walls: no data stands there
    in_wall[:, :2] = walls[np.arange(len(seen)) % len(walls)]
    assert np.median(fitted.disagreement(in_wall, seen_actions)) > 2 * np.median(u_seen)  # 3.0x at seed 0


def test_a_state_grid_gives_each_enumerated_state_its_row_and_any_other_the_outside_row():
    """``index`` (table lookups) against the definition: the row of ``states`` equal to the
    observation, ``S`` when none is; grids with gaps, a negative lowest value, a single value."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        factors = rng.integers(1, 5)
        grid = StateGrid(tuple(np.unique(rng.integers(-3, 12, rng.integers(1, 8))) for _ in range(factors)))
        rows = {tuple(state): row for row, state in enumerate(grid.states)}
        obs = np.concatenate([rng.integers(-6, 16, (300, len(grid.values))), grid.states])
        expected = [rows.get(tuple(o), grid.n_states) for o in obs]
        assert grid.index(obs).tolist() == expected


def test_factored_model_rejects_jumps():
    obs = np.zeros((1, 2, 5), np.int64)
    obs[0, 1, 0] = 5
    jump = Trajectories(obs, np.zeros((1, 1), np.int64), np.array([1]), "offline")
    with pytest.raises(PbrlBenchError, match="factor 0 moves from 0 to 5 in one step"):
        FactoredTransitionEnsemble(NVEC, 3).fit(jump)


class TrueDynamics(FactoredTransitionEnsemble):
    """The exact MiniGrid dynamics in the factored-ensemble interface (two agreeing members)."""

    def predict(self, obs, actions):
        nxt = step_compact(obs, np.asarray(actions), free_cells())
        moves = np.eye(3)[(nxt - obs + 1) % self.nvec]
        ends = ((nxt[:, 0] == nxt[:, 3]) & (nxt[:, 1] == nxt[:, 4])).astype(float)
        return np.stack([moves, moves]), np.stack([ends, ends])

    def move_probabilities(self, obs, actions):
        return self.predict(obs, actions)[0]

    def end_probability(self, next_obs):
        ends = ((next_obs[:, 0] == next_obs[:, 3]) & (next_obs[:, 1] == next_obs[:, 4])).astype(float)
        return np.stack([ends, ends])


def true_model(expert) -> FactoredEnsembleModel:
    dynamics = TrueDynamics(NVEC, 3, n_members=2)
    dynamics.init_ = expert.observations[:, 0]
    return FactoredEnsembleModel(dynamics, expert, ENV.horizon, ENV.r_max, ENV.features, ENV.feature_of)


true_reward = pbrl_bench.TrueReward(step=lambda obs, actions, next_obs, t: ENV.reward(obs, actions, next_obs, t=t))


def test_factored_dp_is_optimal_in_the_true_model(expert):
    model = true_model(expert)
    policy = LEARNERS["factored-dp"]().optimize(model, model.objective(base=true_reward))
    refs = reference_values(ENV)
    result = evaluate(ENV, policy, np.random.default_rng(2))
    three_se = 3 * 100 * result.stderr / (refs.optimal - refs.random)
    assert refs.score(result.value) == pytest.approx(100, abs=three_se)


def test_factored_dp_refuses_a_tabular_model():
    from pbrl_bench.experiment.datasets import episodes_to_trajectories
    from pbrl_bench.experiment.families import model_spec
    from pbrl_bench.testing.chain.environment import ChainEnvironment
    from pbrl_bench.testing.toy import CountsFamily

    chain = ChainEnvironment()
    data = episodes_to_trajectories(chain.generate_episodes("paper", 0), chain.horizon)
    tabular = CountsFamily().fit(data, model_spec(chain), seed=0)
    with pytest.raises(PbrlBenchError) as info:
        LEARNERS["factored-dp"]().optimize(tabular, pbrl_bench.Objective(table=np.zeros((4, 2))))
    assert str(info.value) == ("learner 'FactoredDP' accepts FactoredModel; got EnumerableTableModel "
                               "(EnumerableModel)")


def test_ppo_trains_in_the_learned_model_and_warm_starts(expert):
    model = true_model(expert)
    learner = LEARNERS["sb3-ppo"](total_timesteps=512, warm_timesteps=256, n_envs=8, n_steps=256)
    first = learner.optimize(model, model.objective(base=true_reward), seed=0)
    steps = first.agent.num_timesteps
    second = learner.optimize(model, model.objective(base=true_reward), warm_start=first, seed=1)
    assert second.agent is first.agent and second.agent.num_timesteps > steps
    actions = second.act(expert.observations[:5, 0], 0, np.random.default_rng(0))
    assert actions.shape == (5,) and set(actions.tolist()) <= {0, 1, 2}


def test_a_short_trial_is_reproducible_and_the_same_sealed():
    """Two runs of one config give one curve; the second runs sealed, so the factored model, its
    featurizer (``minigrid_features``) and factored-dp's policies, which refer to the model, also
    cross to and from a sealed worker unchanged."""
    config = dict(env="minigrid-fourrooms", dataset="expert", strategy="sim-oprl", seed=0, budget=10,
                  learner="factored-dp", strategy_params={"n_rollouts": 2})
    short_fit = {"model": functools.partial(pbrl_bench.model_families()["factored"], steps=300)}
    unsealed, sealed = (run_trial(config, plugins=short_fit, sealed=s) for s in (False, True))
    assert list(unsealed["n_prefs"]) == [0, 10] and np.isfinite(unsealed["score"]).all()
    assert sealed["sealed"].all() and not unsealed["sealed"].any()
    assert unsealed.drop(columns="sealed").equals(sealed.drop(columns="sealed"))


def test_feasibility_follows_the_true_moves_and_rejects_impossible_states():
    goal = (3, 1)
    obs = np.array([[[1, 1, 0, *goal], [1, 1, 0, *goal], [9, 3, 0, *goal], [18, 5, 0, *goal]]])
    nxt = np.array([[[2, 1, 0, *goal], [3, 1, 0, *goal], [10, 3, 0, *goal], [18, 5, 0, *goal]]])
    actions = np.full((1, 4), 2)  # forward: a true move, a jump of two, from inside a wall, from the border
    assert ENV.feasible(obs, actions, nxt).tolist() == [[True, False, False, False]]
    assert ENV.terminal(obs, actions, np.array([[[3, 1, 0, *goal]] * 4])).all()
