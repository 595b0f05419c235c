"""The Sepsis simulator (docs/environments.md): the exact P against the sampled simulator,
the index conventions, the absorbing rules, the values of the reference policies."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.evaluation import reference_values
from pbrl_bench.mdp.tabular import greedy_probs, policy_value
from pbrl_bench_plugins.environments.sepsis import Patient, decode_action
from pbrl_bench_plugins.learners.sb3_ppo import SB3PPO, PPOPolicy
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble
from pbrl_bench_plugins.models.tabular_model import EnsembleMeanModel

ENV = pbrl_bench.environments()["sepsis"]
MDP = ENV.tabular_mdp()
S, A = 1440, 8


def hand_index(diabetic, hr, sysbp, oxy, glu, abx, vaso, vent) -> int:
    return diabetic * 720 + hr * 240 + sysbp * 80 + oxy * 40 + glu * 8 + abx * 4 + vaso * 2 + vent


def hand_outcome(p: Patient) -> str:
    """From the text: abnormal = hr≠1, sysbp≠1, oxy≠1, glu≠2; ≥3 death; 0 and untreated discharge."""
    abnormal = (p.hr != 1) + (p.sysbp != 1) + (p.oxy != 1) + (p.glu != 2)
    if abnormal >= 3:
        return "death"
    if abnormal == 0 and not (p.abx or p.vaso or p.vent):
        return "discharge"
    return "alive"


PATIENTS = [Patient.decode(s) for s in range(S)]
OUTCOMES = np.array([hand_outcome(p) for p in PATIENTS])


def test_index_round_trip_and_action_convention():
    ranges = [range(2), range(3), range(3), range(2), range(5), range(2), range(2), range(2)]
    seen = set()
    for factors in itertools.product(*ranges):
        s = hand_index(*factors)
        patient = Patient.decode(s)
        assert (patient.diabetic, patient.hr, patient.sysbp, patient.oxy, patient.glu,
                patient.abx, patient.vaso, patient.vent) == factors
        assert patient.encode() == s
        seen.add(s)
    assert seen == set(range(S))
    for abx, vent, vaso in itertools.product(range(2), repeat=3):
        assert decode_action(4 * abx + 2 * vent + vaso) == (abx, vent, vaso)


def test_rows_are_distributions():
    assert MDP.P.shape == (S, A, S)
    assert (MDP.P >= 0).all()
    np.testing.assert_allclose(MDP.P.sum(axis=-1), 1.0, atol=1e-12)


def test_terminal_states_and_rewards():
    assert MDP.horizon == 20
    np.testing.assert_array_equal(MDP.terminal, OUTCOMES != "alive")
    expected = np.select([OUTCOMES == "death", OUTCOMES == "discharge"], [-1.0, 1.0], 0.0)
    assert MDP.R.shape == (S, A, S)
    np.testing.assert_array_equal(MDP.R[3, 5], expected)
    np.testing.assert_array_equal(MDP.R[S - 1, 0], expected)


def test_next_state_keeps_diabetes_and_takes_the_action_flags():
    """From every state: the next state has the same diabetes and the action's treatment
    flags, so discharge is reachable only under the no-treatment action."""
    for a in range(A):
        abx, vent, vaso = decode_action(a)
        reachable = MDP.P[:, a].sum(axis=0) > 0
        flags_ok = np.array([(p.abx, p.vaso, p.vent) == (abx, vaso, vent) for p in PATIENTS])
        assert not (reachable & ~flags_ok).any()
        if a != 0:
            assert MDP.P[:, a][:, OUTCOMES == "discharge"].sum() == 0.0
    diabetic = np.array([p.diabetic for p in PATIENTS])
    for d in (0, 1):
        assert MDP.P[diabetic == d][:, :, diabetic != d].sum() == 0.0


def test_gym_env_ends_exactly_on_terminal_states_and_pays_the_table():
    gym_env = ENV.make()
    rng = np.random.default_rng(0)
    for episode in range(200):
        s, _ = gym_env.reset(seed=episode)
        start = Patient.decode(s)
        assert not MDP.terminal[s] and start.abx == start.vaso == start.vent == 0
        for t in range(MDP.horizon):
            a = int(rng.integers(A))
            nxt, reward, terminated, truncated, _ = gym_env.step(a)
            assert MDP.P[s, a, nxt] > 0
            assert reward == MDP.R[s, a, nxt]
            assert terminated == bool(MDP.terminal[nxt])
            assert truncated == (t == MDP.horizon - 1 and not terminated)
            s = nxt
            if terminated or truncated:
                break


# Each treatment on / withdrawn / off, diabetic and not, at the edges of the ranges.
PAIRS = [
    (Patient(1, 2, 0, 0, 0, 1, 1, 0), 3),   # diabetic, vaso kept on, vent on, abx withdrawn
    (Patient(1, 0, 0, 1, 4, 0, 1, 1), 7),   # diabetic, low sysbp, everything on
    (Patient(0, 2, 2, 0, 2, 0, 0, 1), 5),   # antibiotics + vasopressors on, vent withdrawn
    (Patient(0, 1, 0, 1, 1, 0, 1, 0), 0),   # vasopressors withdrawn, fluctuation
    (Patient(1, 1, 2, 0, 3, 0, 1, 0), 0),   # diabetic vasopressor withdrawal
    (Patient(0, 0, 1, 0, 4, 1, 0, 1), 1),   # non-diabetic vasopressors on at glucose 4
    (Patient(1, 2, 1, 1, 0, 0, 0, 0), 4),   # diabetic, antibiotics on
    (Patient(0, 1, 1, 1, 2, 1, 1, 1), 2),   # discharge state itself: the same dynamics
]


@pytest.mark.parametrize("patient,action", PAIRS)
def test_sampled_simulator_matches_exact_p(patient, action):
    """20k sampled steps of the gymnasium env against the enumerated P: every frequency
    within 4 standard errors, and no next state outside the support of P."""
    n, s = 20_000, patient.encode()
    gym_env = ENV.make()
    gym_env.reset(seed=s * A + action)
    counts = np.zeros(S)
    for _ in range(n):
        gym_env.reset(options={"state": s})
        counts[gym_env.step(action)[0]] += 1
    p = MDP.P[s, action]
    assert counts[p == 0].sum() == 0
    stderr = np.sqrt(p * (1 - p) / n)
    assert (np.abs(counts / n - p) <= 4 * stderr + 1e-12).all()


def test_initial_distribution_is_the_redraw_rule():
    """Conditioned on a non-terminal start (hand product of the stated marginals) and
    matched by 20k sampled resets."""
    glu = {0: [.05, .15, .6, .15, .05], 1: [.01, .05, .15, .6, .19]}
    hand = np.zeros(S)
    for s, p in enumerate(PATIENTS):
        if p.abx or p.vaso or p.vent or OUTCOMES[s] != "alive":
            continue
        hand[s] = ((0.2 if p.diabetic else 0.8) * [.25, .5, .25][p.hr] * [.25, .5, .25][p.sysbp]
                   * [.2, .8][p.oxy] * glu[p.diabetic][p.glu])
    np.testing.assert_allclose(MDP.init, hand / hand.sum(), atol=1e-12)
    gym_env, n = ENV.make(), 20_000
    counts = np.bincount([gym_env.reset(seed=i)[0] for i in range(n)], minlength=S)
    assert counts[MDP.init == 0].sum() == 0
    stderr = np.sqrt(MDP.init * (1 - MDP.init) / n)
    assert (np.abs(counts / n - MDP.init) <= 4 * stderr + 1e-12).all()


def test_optimal_behaviour_random_values():
    refs = reference_values(ENV)
    optimal = greedy_probs(ENV.optimal_actions(), A)
    behaviour = policy_value(MDP, 0.9 * optimal + 0.1 / A)
    print(f"\nsepsis values: pi-star {refs.optimal:.4f}, eps-optimal behaviour {behaviour:.4f}, "
          f"random {refs.random:.4f}")
    assert policy_value(MDP, optimal) == pytest.approx(refs.optimal)
    assert refs.optimal > behaviour > refs.random


def test_features_and_describe():
    s = hand_index(1, 2, 1, 0, 2, 1, 0, 0)
    assert ENV.feature_of == "next-state"
    f = ENV.features(np.array([[0]]), np.array([[0]]), np.array([[s]]))
    assert f.shape == (1, 1, ENV.feature_dim) == (1, 1, 17) and f.dtype == np.float32
    np.testing.assert_array_equal(f[0, 0], [0, 0, 1, 0, 1, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 1])
    assert ENV.describe(s) == "HR high, SysBP normal, O2 low, glucose normal, diabetic; on: antibiotics"
    assert ENV.describe(hand_index(0, 1, 1, 1, 2, 0, 0, 0)).endswith("non-diabetic; no treatment")
    assert ENV.defaults.batch_size == 100 and ENV.horizon == 20


def test_environment_contract():
    testing = pytest.importorskip("pbrl_bench.testing")
    testing.check_environment(ENV)


def _small_dataset(n_episodes: int) -> Trajectories:
    from pbrl_bench.experiment.datasets import episodes_to_trajectories
    from pbrl_bench.mdp.environment import collect_episodes

    behaviour, _ = ENV.behaviour("paper")
    return episodes_to_trajectories(collect_episodes(ENV.make(), behaviour, n_episodes, 0, 20), 20)


def test_mlp_transition_model_on_1440_states():
    """Trains on the observed rows only and predicts the full table: shapes, distributions,
    and a fit closer to the exact P on the observed rows than the untrained network."""
    data = _small_dataset(100)
    seen = np.zeros((S, A), bool)
    seen[data.observations[:, :-1][data.mask], data.actions[data.mask]] = True
    errors = []
    for steps in (0, 30):
        ensemble = TabularTransitionEnsemble(S, A, kind="mlp", n_members=2, steps=steps, seed=0).fit(data)
        assert ensemble.P_.shape == (2, S, A, S) and ensemble.disagreement_.shape == (S, A)
        np.testing.assert_allclose(ensemble.P_.sum(axis=-1), 1.0, atol=1e-4)
        errors.append(np.abs(ensemble.mean_[seen] - MDP.P[seen]).sum(axis=-1).mean())
    assert errors[1] < errors[0]


def _true_model() -> EnsembleMeanModel:
    """A learned-model stand-in whose members are all the exact P."""
    ensemble = TabularTransitionEnsemble(S, A, kind="counts", n_members=2)
    ensemble.P_ = np.stack([MDP.P, MDP.P])
    ensemble.mean_, ensemble.disagreement_ = MDP.P, np.zeros((S, A))
    ensemble.init_, ensemble.terminal_ = MDP.init, MDP.terminal
    ensemble.visits_ = np.ones((S, A), np.int64)
    return EnsembleMeanModel(ensemble, ENV.horizon, ENV.r_max, ENV.features, ENV.feature_of)


def test_sb3_ppo_reads_off_a_tabular_policy_and_warm_starts():
    model = _true_model()
    learner = SB3PPO(total_timesteps=256, warm_timesteps=256, n_steps=128, batch_size=64, n_epochs=1)
    objective = pbrl_bench.Objective(table=MDP.expected_reward())
    first = learner.optimize(model, objective, seed=0)
    assert isinstance(first, PPOPolicy) and first.probs.shape == (20, S, A)
    np.testing.assert_allclose(first.probs.sum(axis=-1), 1.0)
    second = learner.optimize(model, objective, warm_start=first, seed=1)
    assert second.agent is first.agent and second.agent.num_timesteps >= 512


@pytest.mark.heavy
def test_trial_smoke():
    curve = pbrl_bench.run_trial({"env": "sepsis", "strategy": "oprl-uniform", "budget": 100, "seed": 0})
    assert curve["n_prefs"].tolist() == [0, 100]
    assert np.isfinite(curve["score"]).all()
