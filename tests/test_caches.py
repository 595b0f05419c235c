"""Caches that can't lie: a truncated, bit-flipped, half-written or other-version dataset or fit
cache is reported in one line and rebuilt, never used, and the trial's curve does not change."""

from __future__ import annotations

import json
import logging
from unittest import mock

import numpy as np
import pytest
import torch

import pbrl_bench
from pbrl_bench.experiment.datasets import COMPLETE, data_dir, dataset_id, load_offline, verify_dataset
from pbrl_bench.models.cache import load_cached, save_atomically

pytestmark = pytest.mark.usefixtures("private_data")  # they damage datasets and fits on purpose

HDF5 = "data/main_data.hdf5"


def truncate(path):
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def flip_bit(path):
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0x10
    path.write_bytes(bytes(raw))


def other_version(folder):
    record = json.loads((folder / COMPLETE).read_text())
    (folder / COMPLETE).write_text(json.dumps({**record, "pbrl_bench": "0.0.1"}))


DATASET_FAULTS = {
    "truncated": (lambda folder: truncate(folder / HDF5), "content hash differs"),
    "bit-flipped": (lambda folder: flip_bit(folder / HDF5), "content hash differs"),
    "metadata edited": (lambda folder: flip_bit(folder / "data" / "metadata.json"), "content hash differs"),
    "file removed": (lambda folder: (folder / HDF5).unlink(), "missing or extra"),
    "older version": (lambda folder: (folder / COMPLETE).write_text(""), "older version"),
    "other version": (other_version, "written by"),
}


def one_warning(caplog) -> str:
    lines = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(lines) == 1, lines
    assert "\n" not in lines[0]
    return lines[0]


@pytest.mark.parametrize("fault", list(DATASET_FAULTS))
def test_a_damaged_dataset_is_reported_and_rebuilt(fault, caplog):
    env = pbrl_bench.environments()["star-mdp"]
    clean = load_offline(env, "size-7", seed=2)
    folder = data_dir() / dataset_id("star-mdp", "size-7", 2)
    assert verify_dataset(folder) is None
    damage, reason = DATASET_FAULTS[fault]
    damage(folder)
    assert verify_dataset(folder) is not None
    with caplog.at_level(logging.WARNING):
        rebuilt = load_offline(env, "size-7", seed=2)
    line = one_warning(caplog)
    assert dataset_id("star-mdp", "size-7", 2) in line and reason in line and "rebuilding" in line
    assert verify_dataset(folder) is None
    assert np.array_equal(clean.observations, rebuilt.observations)
    assert np.array_equal(clean.actions, rebuilt.actions)


def test_loading_a_dataset_leaves_it_verifiable():
    env = pbrl_bench.environments()["star-mdp"]
    folder = data_dir() / dataset_id("star-mdp", "size-7", 3)
    for _ in range(2):
        load_offline(env, "size-7", seed=3)
        assert verify_dataset(folder) is None


def test_the_trajectories_of_a_dataset_are_converted_once_and_a_damaged_copy_again(caplog):
    env = pbrl_bench.environments()["star-mdp"]
    first = load_offline(env, "size-7", seed=4)
    [cache] = (data_dir() / "trajectories").glob(f"{dataset_id('star-mdp', 'size-7', 4).rpartition('/')[2]}-*.pt")
    with mock.patch("pbrl_bench.experiment.datasets.episodes_to_trajectories", side_effect=AssertionError):
        second = load_offline(env, "size-7", seed=4)  # from the cache: the episodes are not read
    flip_bit(cache)
    with caplog.at_level(logging.WARNING):
        third = load_offline(env, "size-7", seed=4)
    assert str(cache) in one_warning(caplog)
    for loaded in (second, third):
        for name in ("observations", "actions", "lengths"):
            assert np.array_equal(getattr(first, name), getattr(loaded, name))
            assert getattr(first, name).dtype == getattr(loaded, name).dtype
    assert load_cached(cache) is not None  # written again
    record = data_dir() / dataset_id("star-mdp", "size-7", 4) / COMPLETE
    record.write_text(json.dumps(json.loads(record.read_text())))  # another record (as a rebuild writes)
    with mock.patch("pbrl_bench.experiment.datasets.episodes_to_trajectories", side_effect=AssertionError):
        with pytest.raises(AssertionError):
            load_offline(env, "size-7", seed=4)  # ... is keyed apart: its episodes are read again


PARAMS = [torch.arange(6.0).reshape(2, 3), torch.ones(4)]


def legacy(path):
    torch.save(PARAMS, path)  # what the harness wrote before caches had a header


def half_written(path):
    path.write_bytes(path.read_bytes()[:-7])


def other_stamp(path):
    line, _, payload = path.read_bytes().partition(b"\n")
    header = {**json.loads(line), "format": 0}
    path.write_bytes(json.dumps(header).encode() + b"\n" + payload)


FIT_FAULTS = {"truncated": truncate, "half-written": half_written, "bit-flipped": flip_bit,
              "older version": legacy, "other version": other_stamp, "empty": lambda p: p.write_bytes(b"")}


def test_a_fit_cache_round_trips(tmp_path):
    save_atomically(PARAMS, tmp_path / "fit.pt")
    loaded = load_cached(tmp_path / "fit.pt")
    assert all(torch.equal(a, b) for a, b in zip(PARAMS, loaded, strict=True))
    assert load_cached(tmp_path / "absent.pt") is None


@pytest.mark.parametrize("fault", list(FIT_FAULTS))
def test_a_damaged_fit_cache_is_reported_deleted_and_never_used(fault, tmp_path, caplog):
    path = tmp_path / "fit.pt"
    save_atomically(PARAMS, path)
    FIT_FAULTS[fault](path)
    with caplog.at_level(logging.WARNING):
        assert load_cached(path) is None
    assert str(path) in one_warning(caplog)
    assert not path.exists()


TRIAL = {"env": "star-mdp", "dataset": "size-9", "strategy": "oprl-uniform", "budget": 4, "seed": 0}


def test_a_trial_on_damaged_caches_gives_the_clean_curve(caplog):
    clean = pbrl_bench.run_trial(TRIAL)
    folder = data_dir() / dataset_id("star-mdp", "size-9", 0)
    fits = sorted((data_dir() / "models").glob("transitions-linear-*.pt"), key=lambda p: p.stat().st_mtime)
    assert fits, "the trial should have cached its transition fit"
    flip_bit(folder / HDF5)
    truncate(fits[-1])
    with caplog.at_level(logging.WARNING):
        damaged = pbrl_bench.run_trial(TRIAL)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert any("rebuilding" in w for w in warnings) and any("fit cache" in w for w in warnings)
    assert clean.equals(damaged)
    assert verify_dataset(folder) is None and load_cached(fits[-1]) is not None
