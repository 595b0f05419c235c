"""The dataset cache: Minari-safe ids, reuse of finished builds, rebuild of interrupted ones."""

from __future__ import annotations

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.experiment.datasets import COMPLETE, data_dir, dataset_id, ensure_dataset, load_offline

pytestmark = pytest.mark.usefixtures("private_data")  # they damage datasets and fits on purpose


def test_fractional_variant_names_make_valid_minari_ids():
    env = pbrl_bench.environments()["star-mdp"]
    dataset = ensure_dataset(env, "mix-0.25", seed=3)
    assert dataset_id("star-mdp", "mix-0.25", 3) == "pbrl-bench/star-mdp-mix-0-25-7f651068-seed3-v0"
    assert dataset.total_episodes == 40


def test_interrupted_build_is_rebuilt_and_finished_build_reused():
    env = pbrl_bench.environments()["star-mdp"]
    first = load_offline(env, "size-7", seed=1)
    folder = data_dir() / dataset_id("star-mdp", "size-7", 1)
    stamp = (folder / COMPLETE).stat().st_mtime_ns
    load_offline(env, "size-7", seed=1)
    assert (folder / COMPLETE).stat().st_mtime_ns == stamp  # reused, not rebuilt
    (folder / COMPLETE).unlink()  # as if the build had been killed before finishing
    second = load_offline(env, "size-7", seed=1)
    assert (folder / COMPLETE).exists()
    assert np.array_equal(first.observations, second.observations)
    assert np.array_equal(first.actions, second.actions)


def test_a_nameless_environment_gets_no_dataset(tmp_path, monkeypatch):
    """Datasets are cached under the environment's name: an environment built by its class alone
    (name "") is refused in one line instead of sharing a cache with other nameless ones."""
    monkeypatch.setenv("PBRL_BENCH_DATA", str(tmp_path))
    env = type(pbrl_bench.environments()["star-mdp"])()
    with pytest.raises(PbrlBenchError, match="has no name"):
        ensure_dataset(env, "paper", 0)
    assert not any(tmp_path.rglob("*.hdf5"))
