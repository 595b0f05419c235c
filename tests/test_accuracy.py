"""The models' accuracies of paper Fig. 6 (``experiment/accuracy.py``) and their place in a trial's curve."""

from __future__ import annotations

import numpy as np
import pytest

from pbrl_bench.api import registry
from pbrl_bench.experiment.accuracy import N_PAIRS, AccuracyProbe, transition_accuracy
from pbrl_bench.experiment.evaluation import true_returns
from pbrl_bench.experiment.oracle import admissible
from pbrl_bench.sealed.replies import Checker, InvalidReply
from pbrl_bench.trial.loop import run_trial


@pytest.fixture(scope="module")
def star():
    return registry.environment("star-mdp")


def test_the_true_dynamics_score_100_and_a_model_the_mass_it_puts_where_they_do(star):
    mdp = star.tabular_mdp()
    assert transition_accuracy(mdp.P, mdp.terminal_mask, mdp.P) == pytest.approx(100.0)
    true = np.array([[[1.0, 0.0]], [[0.5, 0.5]]])  # (S, A, S): state 0 moves to 0, state 1 anywhere
    model = np.array([[[0.5, 0.5]], [[0.5, 0.5]]])
    assert transition_accuracy(true, np.zeros(2, bool), model) == 75.0
    assert transition_accuracy(true, np.array([False, True]), model) == 50.0  # a terminal state's row is not taken


def test_the_probe_ranks_pairs_by_their_true_returns(star):
    probe = AccuracyProbe.of(star, np.random.default_rng(0))
    assert len(probe.first_wins) == N_PAIRS and len(probe.drawn) == 2 * N_PAIRS
    truth = lambda t: true_returns(star, t)  # noqa: E731
    assert probe.preferences(truth) == 100.0
    assert probe.preferences(lambda t: -truth(t)) == 0.0
    assert probe.preferences(lambda t: np.zeros(len(t))) == 50.0  # a predicted tie counts half


@pytest.mark.parametrize("absorbing", [False, True])
def test_returns_from_single_steps_are_the_returns_of_the_trajectories_as_the_oracle_scores_them(absorbing):
    sepsis = registry.environment("sepsis")  # random vitals end most sequences early
    probe = AccuracyProbe.of(sepsis, np.random.default_rng(3), absorbing=absorbing)

    def reward(obs, actions, next_obs):  # any reward of a step will do
        return ((7 * obs + 3 * actions + 11 * next_obs) % 5).astype(float)

    def returns_of(t):
        return (reward(t.observations[:, :-1], t.actions, t.observations[:, 1:]) * t.mask).sum(axis=1)

    scored, reasons = admissible(sepsis, probe.drawn)
    assert (scored.lengths < sepsis.horizon).any() and (scored.lengths == probe.lengths).all()
    if absorbing:
        scored = scored.absorbed(np.array([r is not None and r.startswith("true end") for r in reasons]))
    assert np.allclose(probe.predicted(returns_of), returns_of(scored))
    assert (probe.steps.lengths == 1).all()  # the model is shown single steps, never where a sequence ended


def test_an_environment_without_tables_has_no_probe():
    assert AccuracyProbe.of(registry.environment("halfcheetah"), np.random.default_rng(0)) is None


def test_a_trial_curve_records_both_accuracies_sealed_or_not():
    config = {"env": "star-mdp", "dataset": "size-20", "strategy": "oprl-uniform", "seed": 1, "budget": 8}
    unsealed = run_trial(config)
    sealed = run_trial(config, sealed=True)
    columns = ["n_prefs", "score", "transition_accuracy", "preference_accuracy"]
    assert unsealed[columns].equals(sealed[columns])
    assert unsealed["transition_accuracy"].between(0, 100).all() and unsealed["transition_accuracy"].nunique() == 1
    assert unsealed["preference_accuracy"].between(0, 100).all()
    assert unsealed["preference_accuracy"].iloc[-1] > unsealed["preference_accuracy"].iloc[0]  # 8 labels teach


@pytest.mark.parametrize("values, n", [(np.zeros(3), 4), (np.array([0.0, np.nan]), 2), (np.zeros(2, int), 2)])
def test_a_sealed_worker_s_returns_are_checked(values, n):
    checker = Checker("s", None, None, 3)
    with pytest.raises(InvalidReply, match="sealed strategy 's' answered returns of shape"):
        checker.returns({"returns": values}, n)


def test_a_sweep_with_accuracies_is_plotted_and_one_without_or_off_any_axis_is_not(tmp_path):
    import pandas as pd

    from pbrl_bench.report.plots import plot_accuracies

    rows = [dict(env="star-mdp", dataset=dataset, strategy=strategy, labeller="det", learner="dp", seed=seed,
                 online=False, n_prefs=n, score=50.0, trial_id=f"{dataset}-{strategy}-{seed}",
                 transition_accuracy=None if strategy == "pi-star-offline" else 30 + 40 * (dataset == "size-500"),
                 preference_accuracy=None if strategy == "pi-star-offline" else 50.0 + n)
            for dataset in ("size-5", "size-500") for seed in range(3)
            for strategy, checkpoints in (("pi-star-offline", [0]), ("sim-oprl", [0, 10, 20]))
            for n in checkpoints]
    curves = pd.DataFrame(rows).assign(lambda_T=1.0, lambda_R=0.1, reward_model="mlp", termination="end")
    (written,) = plot_accuracies(curves, tmp_path / "board")
    assert written.name == "board-star-mdp-offline-episodes-accuracy.png" and written.stat().st_size > 10_000
    unrecorded = curves.drop(columns=["transition_accuracy", "preference_accuracy"])
    assert plot_accuracies(unrecorded, tmp_path / "x") == []
    no_sweep = curves.assign(dataset="paper")  # accuracies recorded, but on no dataset axis
    assert plot_accuracies(no_sweep, tmp_path / "y") == [] and not list(tmp_path.glob("y*"))
