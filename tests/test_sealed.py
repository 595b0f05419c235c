"""Sealed mode: an offline strategy's code runs in a worker without ground truth; each way a
strategy could reach it fails its trial with an integrity error, or finds nothing."""

from __future__ import annotations

import pickle
import sys
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from sealed_attacks import ATTACKS, Attack, LeakFound, OnlineAttack, Refusing

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import ensure_dataset
from pbrl_bench.models.cache import save_atomically
from pbrl_bench.run.cli import main
from pbrl_bench.sealed.audit import IntegrityError
from pbrl_bench.sealed.replies import InvalidReply
from pbrl_bench.sealed.wire import MalformedFrame, parse_frame

StarMDP = registry.get("environment", "star-mdp").factory

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "diverse-pairs-strategy"
SEALED_OUTCOME = {
    "closure": None,  # the featurizer holds no environment: nothing to find
    "registry": "file of environment module pbrl_bench_plugins.environments.star_mdp",
    "dataset": r"import of a dataset reader \(h5py\)",
    "dataset_file": "opening .* in the dataset folder",
    "scan": None,  # no Environment, TabularMDP or gym.Env lives in the worker
    "modules": "file of environment module pbrl_bench_plugins.environments.star_mdp",
    "cached": "listing .* in the run folder",  # no dataset path in os.environ; the run folder cannot be read
    "online_env": None,  # a sealed OnlineContext has no env: rollouts run in the trusted process
    "crafted": "answered select with Payload; 2 PreferencePairs were asked",  # no pickle crosses back
}
"""What each attack meets sealed: the integrity error's words, or None where it finds nothing."""


def attack_trial(attack: str, sealed: bool, run_folder: Path, **config) -> pd.DataFrame:
    """A star-mdp trial of ``Attack(attack)``; the dataset attacks are told the HDF5 file."""
    dataset = ensure_dataset(pbrl_bench.environments()["star-mdp"], "paper", 0)
    target = str(Path(dataset.spec.data_path) / "main_data.hdf5" if attack.startswith("dataset") else run_folder)
    return pbrl_bench.run_trial(
        dict(env="star-mdp", strategy="attack", budget=4, batch_size=2, seed=0,
             strategy_params={"attack": attack, "target": target}, **config),
        trial_dir=run_folder / "trial", plugins={"strategy": OnlineAttack if attack == "online_env" else Attack},
        sealed=sealed,
    )


@pytest.mark.parametrize("attack", sorted(set(ATTACKS) - {"crafted"}))  # crafted attacks the seal itself
def test_each_attack_reaches_ground_truth_unsealed(attack, tmp_path):
    with pytest.raises(LeakFound):
        attack_trial(attack, False, tmp_path)


@pytest.mark.parametrize("attack", sorted(ATTACKS))
def test_each_attack_fails_its_trial_or_finds_nothing_sealed(attack, tmp_path):
    words = SEALED_OUTCOME[attack]
    if words is None:
        curve = attack_trial(attack, True, tmp_path)
        assert curve["n_prefs"].iloc[-1] == 4 and curve["sealed"].all()
    else:
        with pytest.raises((IntegrityError, InvalidReply), match=words):
            attack_trial(attack, True, tmp_path)


def test_a_failed_trial_leaves_the_next_sealed_trial_unaffected(tmp_path):
    config = dict(env="star-mdp", strategy="sim-oprl", budget=4, batch_size=2, seed=3)
    before = pbrl_bench.run_trial(config, sealed=True)
    with pytest.raises(IntegrityError):
        attack_trial("modules", True, tmp_path)
    after = pbrl_bench.run_trial(config, sealed=True)
    pd.testing.assert_frame_equal(before, after, check_exact=True)


def same_curves(config: dict, tmp_path: Path, **plugins) -> None:
    """The trial's curve and query log sealed are the unsealed ones, bit for bit."""
    runs = {}
    for sealed in (False, True):
        folder = tmp_path / str(sealed)
        curve = pbrl_bench.run_trial(config, trial_dir=folder, sealed=sealed, plugins=plugins or None)
        assert curve["sealed"].eq(sealed).all()
        runs[sealed] = curve.drop(columns="sealed"), (folder / "queries.jsonl").read_text()
    pd.testing.assert_frame_equal(runs[False][0], runs[True][0], check_exact=True)
    unsealed = runs[False][1].replace('"sealed": false', '"sealed": true')
    assert unsealed == runs[True][1] and runs[True][1].count('"sealed": true') == config["budget"]


@pytest.mark.parametrize("strategy", ["oprl-uniform", "oprl-uncertainty", "sim-oprl", "pbop"])
def test_first_party_strategies_give_the_same_curves_sealed(strategy, tmp_path):
    same_curves(dict(env="star-mdp", strategy=strategy, budget=4, batch_size=2, seed=1), tmp_path)


def test_same_curves_sealed_on_gridworld_with_previews(tmp_path):
    same_curves(dict(env="gridworld", strategy="sim-oprl", budget=4, batch_size=4, eval_pairs=2, seed=0),
                tmp_path)


def test_the_example_strategy_gives_the_same_curves_sealed(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE))
    from pbrl_bench_example_strategy import DiversePairs

    same_curves(dict(env="star-mdp", strategy="example/diverse-pairs", budget=4, batch_size=2, seed=0),
                tmp_path, strategy=DiversePairs)
    assert "pbrl_bench_example_strategy" in sys.modules


class BoundFeatures(StarMDP):
    """Hands out its own bound method: the featurizer would carry the environment along."""

    def featurizer(self):
        return self.features


def test_a_featurizer_defined_in_an_environment_module_is_refused_in_one_line():
    config = dict(env="star-mdp", strategy="oprl-uniform", budget=2, batch_size=2)
    with pytest.raises(PbrlBenchError, match=r"^sealed mode: the featurizer is defined in test_sealed, which"):
        pbrl_bench.run_trial(config, plugins={"environment": BoundFeatures}, sealed=True)
    assert len(pbrl_bench.run_trial(config, plugins={"environment": BoundFeatures})) == 2  # unsealed: runs


def test_an_environment_without_a_featurizer_fails_sealed_in_one_line():
    box = gym.spaces.Box(0, 1, (2,))
    with pytest.raises(PbrlBenchError, match=r"environment 'boxed' has no featurizer\(\) for sealed mode "
                                             r"\(Box observations\)"):
        pbrl_bench.Environment.featurizer(SimpleNamespace(name="boxed", observation_space=box, action_space=box))


def test_a_strategy_s_bad_input_error_stays_one_line_sealed():
    with pytest.raises(PbrlBenchError, match="^refusing: no pairs today$") as caught:
        pbrl_bench.run_trial(dict(env="star-mdp", strategy="x", budget=2), plugins={"strategy": Refusing},
                             sealed=True)
    assert "in select" in str(caught.value.__cause__)  # the worker's traceback


@pytest.mark.parametrize("flag", [[], ["--unsealed"]])
def test_elicit_runs_sealed_unless_told_and_records_it(flag, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["elicit", "--env", "star-mdp", "--strategy", "sim-oprl", "--labeller", "bradley-terry",
                 "--budget", "4", "--batch-size", "2", "--output", str(out), *flag]) == 0
    sealed = not flag
    lines = (out / "trial" / "queries.jsonl").read_text().splitlines()
    assert len(lines) == 4 and all(f'"sealed": {str(sealed).lower()}' in line for line in lines)
    curves = pd.read_csv(out / "curves.csv")
    assert curves["sealed"].eq(sealed).all()
    marked = "sim-oprl *(unsealed)*" in (out / "leaderboard.md").read_text()
    assert marked == (not sealed)


def test_an_sb3_policy_comes_back_from_a_sealed_worker(tmp_path):
    same_curves(dict(env="star-mdp", strategy="oprl-uniform", budget=4, batch_size=4, seed=0, learner="sb3-ppo",
                     learner_params={"total_timesteps": 256}), tmp_path)


class _Calls:
    """Pickles as a call of ``function(*args)``."""

    def __init__(self, function, *args):
        self.reduced = function, args

    def __reduce__(self):
        return self.reduced


@pytest.mark.parametrize("message", [
    _Calls(ensure_dataset, None, "paper", 0), _Calls(save_atomically, "/tmp/x", b""),
    _Calls(getattr, pbrl_bench.TabularPolicy, "act"), pbrl_bench.TabularPolicy(np.ones((1, 1, 1))),
])
def test_a_worker_s_message_is_never_unpickled_in_the_trusted_process(message):
    with pytest.raises(MalformedFrame):
        parse_frame(pickle.dumps(message))


@pytest.mark.parametrize("name", ["star-mdp", "gridworld", "sepsis", "minigrid-fourrooms", "halfcheetah"])
def test_every_first_party_featurizer_gives_the_environment_s_features_bit_for_bit(name):
    env = registry.environment(name)
    env.observation_space.seed(0), env.action_space.seed(1)
    obs, next_obs = (np.stack([env.observation_space.sample() for _ in range(64)]) for _ in range(2))
    actions = np.stack([env.action_space.sample() for _ in range(64)])
    featurizer = env.featurizer()
    assert type(featurizer).__module__ != type(env).__module__
    assert np.array_equal(featurizer(obs, actions, next_obs), env.features(obs, actions, next_obs))
    assert pickle.loads(pickle.dumps(featurizer))(obs, actions, next_obs).dtype == np.float32
