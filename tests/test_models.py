"""The shared models: transition ensembles (T_hat, u_T) and reward ensembles (R_hat, u_P)."""

from __future__ import annotations

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import RewardEnsemble, preference_uncertainty, reward_uncertainty
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
from pbrl_bench_plugins.models.tabular_model import TabularModel

STAR = pbrl_bench.environments()["star-mdp"]
TRUE_P = STAR.tabular_mdp().P
# what the paper behaviour tries: a0 at s0, a3 then a0 at s1, a2 at s3 (s2 is only ever
# reached on the last step, so no decision is taken there)
VISITED = [(0, 0), (1, 3), (3, 2), (1, 0)]
UNSEEN = [(s, a) for s in range(5) for a in range(4) if (s, a) not in VISITED]


@pytest.fixture(scope="module")
def star_data():
    return episodes_to_trajectories(STAR.generate_episodes("size-300", 0), STAR.horizon)


@pytest.fixture(scope="module", params=["counts", "linear", "mlp"])
def fitted(request, star_data):
    return request.param, TabularTransitionEnsemble(5, 4, kind=request.param, seed=0).fit(star_data)


def test_the_fixture_visits_what_we_think(star_data):
    s = star_data.observations[:, :-1][star_data.mask]
    a = star_data.actions[star_data.mask]
    tried = set(zip(s.tolist(), a.tolist(), strict=True))
    assert tried == set(VISITED)


def test_transition_ensemble_recovers_the_true_p_where_visited(fitted):
    kind, ensemble = fitted
    assert ensemble.P_.shape == (5, 5, 4, 5)
    np.testing.assert_allclose(ensemble.P_.sum(-1), 1.0, atol=1e-5)
    for s, a in VISITED:
        error = np.abs(ensemble.mean_[s, a] - TRUE_P[s, a]).sum()
        assert error < 0.15, f"{kind}: L1 error {error:.3f} at (s{s}, a{a})"


def test_u_t_is_larger_where_the_data_says_nothing(fitted):
    kind, ensemble = fitted
    model = TabularModel(ensemble, STAR.horizon, STAR.r_max, STAR.features, STAR.feature_of)
    u = model.u_T(np.arange(5)[:, None], np.arange(4)[None])
    assert u.shape == (5, 4) and (u >= 0).all()
    np.testing.assert_allclose(u, STAR.r_max * ensemble.disagreement_)
    visited = np.array([u[sa] for sa in VISITED])
    unseen = np.array([u[sa] for sa in UNSEEN])
    assert unseen.mean() > 3 * visited.mean(), (kind, visited, unseen)
    # states never acted in (s2, s4) share nothing with the data, even for the MLP
    assert min(u[s, a] for s in (2, 4) for a in range(4)) > visited.max(), kind
    if kind != "mlp":  # per-(s, a) parameters: every unseen pair is uncertain
        assert unseen.min() > visited.max(), kind


def test_u_t_is_zero_when_members_agree():
    data = episodes_to_trajectories(STAR.generate_episodes("size-50", 0), STAR.horizon)
    ensemble = TabularTransitionEnsemble(5, 4, kind="counts", n_members=1).fit(data)
    assert (ensemble.disagreement_ == 0).all()


def test_transition_fit_is_deterministic_given_its_seed(star_data):
    a = TabularTransitionEnsemble(5, 4, kind="mlp", seed=3).fit(star_data).P_
    b = TabularTransitionEnsemble(5, 4, kind="mlp", seed=3).fit(star_data).P_
    c = TabularTransitionEnsemble(5, 4, kind="mlp", seed=4).fit(star_data).P_
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("kind", ["linear", "mlp"])
def test_a_cached_fit_is_the_fit(kind, star_data, tmp_path):
    fresh = TabularTransitionEnsemble(5, 4, kind=kind, seed=3).fit(star_data)
    stored = TabularTransitionEnsemble(5, 4, kind=kind, seed=3).fit(star_data, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.pt"))) == 1
    reused = TabularTransitionEnsemble(5, 4, kind=kind, seed=3).fit(star_data, cache_dir=tmp_path)
    np.testing.assert_array_equal(fresh.P_, stored.P_)
    np.testing.assert_array_equal(fresh.P_, reused.P_)
    other = TabularTransitionEnsemble(5, 4, kind=kind, seed=4).fit(star_data, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.pt"))) == 2 and not np.array_equal(other.P_, fresh.P_)


def test_a_warm_started_refit_continues_from_the_previous_parameters(star_data):
    previous = TabularTransitionEnsemble(5, 4, kind="mlp", seed=3).fit(star_data)
    unchanged = TabularTransitionEnsemble(5, 4, kind="mlp", steps=0, seed=9).fit(star_data, warm_start=previous)
    np.testing.assert_array_equal(unchanged.P_, previous.P_)
    cold = TabularTransitionEnsemble(5, 4, kind="mlp", steps=20, seed=9).fit(star_data)
    warm = TabularTransitionEnsemble(5, 4, kind="mlp", steps=20, seed=9).fit(star_data, warm_start=previous)
    for s, a in VISITED:  # 20 steps from scratch are not enough; from the previous fit they are
        assert np.abs(warm.mean_[s, a] - TRUE_P[s, a]).sum() < 0.15
    assert max(np.abs(cold.mean_[s, a] - TRUE_P[s, a]).sum() for s, a in VISITED) > 0.15


W = np.array([0.0, 1.0, 3.0, -2.0, 5.0])  # a known linear reward on one-hot states


def preferences(n: int = 80, horizon: int = 4, seed: int = 0):
    """Random state sequences labelled deterministically by the return under ``W``."""
    rng = np.random.default_rng(seed)
    s1, s2 = rng.integers(0, 5, (n, horizon)), rng.integers(0, 5, (n, horizon))
    r1, r2 = W[s1].sum(1), W[s2].sum(1)
    keep = r1 != r2
    eye = np.eye(5, dtype=np.float32)
    mask = np.ones((keep.sum(), horizon), bool)
    return eye[s1[keep]], mask, eye[s2[keep]], mask, (r1 > r2)[keep].astype(np.int64)


@pytest.mark.parametrize("kind", ["linear", "mlp"])
def test_reward_ensemble_ranks_states_like_the_true_reward(kind):
    ensemble = RewardEnsemble(5, kind=kind, seed=0).fit(*preferences(), np.random.default_rng(1))
    per_state = ensemble.step_rewards(np.eye(5, dtype=np.float32))
    assert per_state.shape == (5, 5)
    np.testing.assert_array_equal(np.argsort(per_state.mean(axis=0)), np.argsort(W))
    # ... and predicts held-out preferences
    f1, m1, f2, m2, labels = preferences(seed=5)
    predicted = (ensemble.returns(f1, m1).mean(0) > ensemble.returns(f2, m2).mean(0)).astype(int)
    assert (predicted == labels).mean() > 0.9


def test_u_p_is_zero_for_identical_trajectories():
    ensemble = RewardEnsemble(5, kind="mlp", seed=0).fit(*preferences(), np.random.default_rng(1))
    f1, m1, f2, m2, _ = preferences(seed=9)
    same = preference_uncertainty(ensemble.returns(f1, m1), ensemble.returns(f1, m1))
    assert same.shape == (len(f1),)
    np.testing.assert_array_equal(same, 0.0)
    different = preference_uncertainty(
        ensemble.returns(f1, m1), ensemble.returns(f2, m2)
    )
    assert (different >= 0).all() and (different <= 1).all() and different.max() > 0


def test_u_p_is_the_max_pairwise_gap_of_member_probabilities():
    first = np.array([[0.0], [1.0], [3.0]])  # (E=3, N=1) returns of the first trajectory
    second = np.zeros((3, 1))
    p = 1 / (1 + np.exp(-first[:, 0]))
    expected = p.max() - p.min()
    np.testing.assert_allclose(preference_uncertainty(first, second), [expected])


def test_untrained_reward_members_disagree_and_fit_restarts_from_init():
    ensemble = RewardEnsemble(5, kind="linear", seed=0)
    before = ensemble.step_rewards(np.eye(5, dtype=np.float32))
    assert reward_uncertainty(before).min() > 0
    data = preferences()
    a = ensemble.fit(*data, np.random.default_rng(1)).step_rewards(np.eye(5, dtype=np.float32))
    b = ensemble.fit(*data, np.random.default_rng(1)).step_rewards(np.eye(5, dtype=np.float32))
    np.testing.assert_array_equal(a, b)
