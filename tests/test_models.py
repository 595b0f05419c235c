"""The shared models: transition ensembles (T_hat, u_T) and reward ensembles (R_hat, u_P)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import pbrl_bench
from pbrl_bench import RewardEnsemble, preference_uncertainty, reward_uncertainty
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench.mdp.tabular import policy_value
from pbrl_bench.models.enumerable import EnumerableTableModel
from pbrl_bench.models.reward import RefitMode
from pbrl_bench_plugins.models.tabular import LogsumexpAndPick, TabularTransitionEnsemble
from pbrl_bench_plugins.models.tabular_model import EnsembleMeanModel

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
    """The members' disagreement alone (``unseen="disagreement"``) is larger off the data."""
    kind, ensemble = fitted
    model = EnsembleMeanModel(ensemble, STAR.horizon, STAR.r_max, STAR.features, STAR.feature_of,
                              unseen="disagreement")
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


def test_unseen_pairs_get_the_largest_u_t(fitted):
    """``unseen="max"`` (the default): an action the data never took in a state it acted in gets
    ``2·r_max`` whatever the members say; tried pairs, and states never acted in, keep their
    disagreement."""
    kind, ensemble = fitted
    model = EnsembleMeanModel(ensemble, STAR.horizon, STAR.r_max, STAR.features, STAR.feature_of)
    u = model.u_T(np.arange(5)[:, None], np.arange(4)[None])
    acted = ensemble.visits_.sum(axis=1, keepdims=True) > 0
    untried = (ensemble.visits_ == 0) & acted
    assert untried.any() and (~acted).any()
    np.testing.assert_array_equal(u[untried], 2 * STAR.r_max)
    np.testing.assert_allclose(u[~untried], STAR.r_max * ensemble.disagreement_[~untried])
    assert all(ensemble.visits_[sa] > 0 for sa in VISITED) and all(ensemble.visits_[sa] == 0 for sa in UNSEEN)


@pytest.mark.parametrize("value", ["max", "disagreement"])
def test_the_u_t_unseen_reading_reaches_the_tabular_families(value, star_data):
    """The reading ``u_T_unseen`` is the model family's ``unseen``, through ``ModelSpec.options``."""
    from pbrl_bench.experiment.families import model_spec

    env = type(STAR)()
    env.use_readings({"u_T_unseen": value})
    model = pbrl_bench.model_families()["counts"]().fit(star_data, model_spec(env), seed=0)
    u = model.u_T(np.arange(5)[:, None], np.arange(4)[None])
    assert model.unseen == value
    assert bool(u[0, 1] == 2 * STAR.r_max) is (value == "max")  # s0 a1: never tried where the data acts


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


def test_the_fused_cross_entropy_gradient_is_autograds_to_the_bit():
    gen = torch.Generator().manual_seed(0)
    hidden, weight = torch.randn(3, 40, 8, generator=gen), torch.randn(3, 8, 30, generator=gen)
    pairs = torch.unique(torch.randint(0, 30, (60, 2), generator=gen), dim=0)
    rows, cols = pairs[:, 0] % 40, pairs[:, 1]
    pair_w, row_w = torch.rand(3, len(pairs), generator=gen), torch.rand(3, 40, generator=gen)

    def gradients(fused: bool) -> tuple[torch.Tensor, torch.Tensor]:
        h, w = hidden.clone().requires_grad_(), weight.clone().requires_grad_()
        logits = torch.bmm(h, w)
        if fused:
            lse, picked = LogsumexpAndPick.apply(logits, rows, cols)
        else:
            lse, picked = torch.logsumexp(logits, -1), logits[:, rows, cols]
        ((row_w * lse).sum(1) - (pair_w * picked).sum(1)).sum().backward()
        return h.grad, w.grad

    for ours, autograd in zip(gradients(True), gradients(False)):
        assert torch.equal(ours, autograd)
    assert not torch.equal(gradients(True)[1], torch.zeros_like(weight))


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
    ensemble = RewardEnsemble(5, kind="linear", seed=0, refit="restart")
    before = ensemble.step_rewards(np.eye(5, dtype=np.float32))
    assert reward_uncertainty(before).min() > 0
    data = preferences()
    a = ensemble.fit(*data, np.random.default_rng(1)).step_rewards(np.eye(5, dtype=np.float32))
    b = ensemble.fit(*data, np.random.default_rng(1)).step_rewards(np.eye(5, dtype=np.float32))
    np.testing.assert_array_equal(a, b)


FAR = np.eye(8, dtype=np.float32)[4:]  # one-hot states 4..7: in no preference of `near_preferences`


def near_preferences(n: int, seed: int = 0):
    """Length-3 sequences of states 0..3 only (of 8), labelled by the return under 0, 1, 2, 3."""
    rng = np.random.default_rng(seed)
    s1, s2 = rng.integers(0, 4, (n, 3)), rng.integers(0, 4, (n, 3))
    eye, mask = np.eye(8, dtype=np.float32), np.ones((n, 3), bool)
    return eye[s1], mask, eye[s2], mask, (s1.sum(1) > s2.sum(1)).astype(np.int64)


def far_changes(refit: RefitMode, seed: int = 0) -> float:
    """Mean |change| of the member rewards of FAR over 4 refits that each add one preference."""
    data = near_preferences(24, seed)
    ensemble = RewardEnsemble(8, kind="mlp", scale=20.0, seed=seed, refit=refit)
    rng = np.random.default_rng(seed)
    before = ensemble.fit(*(a[:20] for a in data), rng).step_rewards(FAR)
    changes = []
    for n in range(21, 25):
        after = ensemble.fit(*(a[:n] for a in data), rng).step_rewards(FAR)
        changes.append(np.abs(after - before).mean())
        before = after
    return float(np.mean(changes))


def test_warm_refits_move_unconstrained_rewards_much_less_than_restarts():
    restart, warm = far_changes("restart"), far_changes("warm")
    assert restart > 0.3  # a new bootstrap and a fresh start move them by a sizeable part of the prior
    assert warm < 0.5 * restart, (warm, restart)


def test_bootstrap_weights_of_old_preferences_are_kept_when_new_ones_arrive():
    data = near_preferences(12)
    ensemble = RewardEnsemble(8, kind="mlp", steps=5, seed=0)
    rng = np.random.default_rng(0)
    ensemble.fit(*(a[:8] for a in data), rng)
    old = ensemble.weights_.copy()
    assert old.shape == (5, 8) and ensemble.n_seen == 8
    ensemble.fit(*data, rng)
    assert ensemble.weights_.shape == (5, 12)
    np.testing.assert_array_equal(ensemble.weights_[:, :8], old)
    ensemble.fit(*data, rng)  # the same preferences again: nothing new is drawn
    assert ensemble.weights_.shape == (5, 12)
    np.testing.assert_array_equal(ensemble.weights_[:, :8], old)


@pytest.mark.parametrize("refit", ["warm", "restart"])
def test_a_warm_refit_continues_from_the_previous_fit_and_a_restart_from_the_init(refit):
    data = near_preferences(12)
    ensemble = RewardEnsemble(8, kind="mlp", steps=50, seed=0, refit=refit)
    init = ensemble.step_rewards(FAR)
    fitted = ensemble.fit(*(a[:8] for a in data), np.random.default_rng(0)).step_rewards(FAR)
    assert np.abs(fitted - init).max() > 0.1
    ensemble.steps = 0  # a refit with no Adam steps shows where it starts from
    start = ensemble.fit(*data, np.random.default_rng(0)).step_rewards(FAR)
    np.testing.assert_array_equal(start, fitted if refit == "warm" else init)


def test_a_fit_on_preferences_that_do_not_extend_the_seen_ones_starts_over():
    data, other = near_preferences(12, seed=0), near_preferences(10, seed=1)
    reused = RewardEnsemble(8, kind="mlp", steps=20, seed=0)
    reused.fit(*data, np.random.default_rng(0))
    fresh = RewardEnsemble(8, kind="mlp", steps=20, seed=0)
    a = reused.fit(*other, np.random.default_rng(3))
    b = fresh.fit(*other, np.random.default_rng(3))
    np.testing.assert_array_equal(a.weights_, b.weights_)
    np.testing.assert_array_equal(a.step_rewards(FAR), b.step_rewards(FAR))


@pytest.mark.parametrize("refit", ["warm", "restart"])
def test_reward_refits_are_deterministic_given_the_rng(refit):
    data = near_preferences(12)

    def sequence(rng_seed: int) -> np.ndarray:
        ensemble = RewardEnsemble(8, kind="mlp", steps=30, seed=0, refit=refit)
        rng = np.random.default_rng(rng_seed)
        for n in (4, 8, 12):
            ensemble.fit(*(a[:n] for a in data), rng)
        return ensemble.step_rewards(np.eye(8, dtype=np.float32))

    np.testing.assert_array_equal(sequence(1), sequence(1))
    assert not np.array_equal(sequence(1), sequence(2))


def test_an_unknown_refit_mode_is_refused():
    with pytest.raises(ValueError, match="refit"):
        RewardEnsemble(8, refit="cold")  # type: ignore[arg-type]


def test_trajectories_absorbed_turn_padding_into_decisions():
    batch = Trajectories(np.array([[0, 2, 2, 2], [0, 1, 1, 3]]), np.array([[1, 0, 0], [1, 1, 2]]),
                         np.array([1, 3]), "offline")
    absorbed = batch.absorbed()
    assert absorbed.lengths.tolist() == [3, 3]
    assert absorbed.actions[0].tolist() == [1, 1, 1] and absorbed.actions[1].tolist() == [1, 1, 2]
    assert batch.absorbed(np.array([False, True])).lengths.tolist() == [1, 3]


def test_an_absorbing_table_model_loops_on_its_terminal_states_and_charges_them_each_step():
    """State 1 is terminal: read as absorbing it loops on itself with u_T 0, so an objective paying
    −1 there is paid on every remaining decision, while the ending model pays it once."""
    P = np.zeros((3, 1, 3))
    P[0, 0, 1] = P[1, 0, 0] = P[2, 0, 2] = 1.0
    model = EnumerableTableModel(P, np.array([1.0, 0, 0]), np.array([False, True, False]), np.full((3, 1), 0.5), 4,
                       lambda o, a, n: np.eye(3)[n], "next-state")
    absorbing = model.absorbing()
    assert absorbing.P[1, 0].tolist() == [0, 1, 0] and not absorbing.terminal.any()
    assert absorbing.u_T(np.array([1]), np.array([0])).tolist() == [0.0]
    assert model.P[1, 0].tolist() == [1, 0, 0] and model.terminal[1]  # the original is unchanged
    penalty = Objective(table=np.array([[0.0], [-1.0], [0.0]]))
    ends = policy_value(model.as_mdp(penalty), np.ones((4, 3, 1)))
    absorbs = policy_value(absorbing.as_mdp(penalty), np.ones((4, 3, 1)))
    assert ends == pytest.approx(0.0) and absorbs == pytest.approx(-3.0)


def test_a_fit_on_pairs_without_a_step_keeps_the_members():
    """The oracle may cut both trajectories of every pair at their first step (model rollouts the
    true dynamics reject at once, as Sim-OPRL without rollout pessimism produced on Star MDP): the
    labels then say nothing and the members stay as they were (this fit raised a ValueError)."""
    rewards = RewardEnsemble(4, kind="mlp", seed=0)
    feats, full = np.eye(4)[None, :2].repeat(3, axis=0), np.ones((3, 2), bool)
    before = rewards.returns(feats, full)
    rewards.fit(feats, ~full, feats, ~full, np.ones(3), np.random.default_rng(0))
    assert np.array_equal(rewards.returns(feats, full), before)
