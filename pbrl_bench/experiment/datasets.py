"""Offline datasets: built locally as Minari datasets, cached, loaded reward-free."""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
import os
import shutil
import warnings
from pathlib import Path

import numpy as np

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.config import file_name
from pbrl_bench.models.cache import load_cached, save_atomically, sha256_file, stamp

log = logging.getLogger(__name__)
COMPLETE = "pbrl-bench-complete"
"""Record written once a dataset is fully built: the cache stamp and the SHA-256 of every file.
A folder without it, or whose files no longer hash as it says, is rebuilt."""


def data_dir() -> Path:
    """Root of the dataset cache: ``PBRL_BENCH_DATA``, else ``MINARI_DATASETS_PATH``,
    else ``~/.cache/pbrl-bench/datasets``."""
    root = os.environ.get("PBRL_BENCH_DATA") or os.environ.get("MINARI_DATASETS_PATH")
    return Path(root or Path.home() / ".cache" / "pbrl-bench" / "datasets").expanduser()


def dataset_id(env_name: str, variant: str, seed: int, tag: str = "") -> str:
    """Minari id of one generated dataset, e.g. ``pbrl-bench/star-mdp-paper-seed0-v0``.

    Names pass through :func:`~pbrl_bench.experiment.config.file_name` (Minari ids allow only
    letters, digits, ``-`` and ``_``), so ``mix-0.25`` is stored as ``mix-0-25-7f651068``.
    ``tag``: the environment's :meth:`~pbrl_bench.Environment.dataset_tag` (the readings that
    change the episodes), placed after the variant when not empty.
    """
    tagged = f"{file_name(variant)}-{file_name(tag)}" if tag else file_name(variant)
    return f"pbrl-bench/{file_name(env_name)}-{tagged}-seed{seed}-v0"


def check_variant(env: Environment, variant: str) -> None:
    """Raise a one-line error when ``env`` cannot build dataset ``variant``."""
    if env.accepts_dataset(variant):
        return
    raise PbrlBenchError(
        f"unknown dataset {variant!r} for environment {env.name!r}; allowed: {', '.join(env.dataset_variants)}"
    )


def _minari():
    os.environ["MINARI_DATASETS_PATH"] = str(data_dir())
    import minari

    return minari


def dataset_cached(env: Environment, variant: str, seed: int) -> bool:
    """Whether :func:`ensure_dataset` would load (env, variant, seed) without building it: cached,
    intact and stamped by this harness. One-line error on a variant ``env`` cannot build."""
    check_variant(env, variant)
    return verify_dataset(data_dir() / dataset_id(env.name, variant, seed, env.dataset_tag(variant))) is None


def ensure_dataset(env: Environment, variant: str, seed: int):
    """The cached Minari dataset for (env, variant, seed), generated if missing.

    A cached dataset is used only when its files hash as its :data:`COMPLETE` record says and
    the record's stamp is this harness's (:func:`~pbrl_bench.models.cache.stamp`); otherwise the
    problem is logged in one line and the dataset rebuilt (deterministically, from the seed).
    Builds hold a lock per dataset, so concurrent processes build it once.
    """
    if not env.name:  # datasets are cached under the name: two nameless environments would share one
        raise PbrlBenchError(f"{type(env).__name__} has no name, so its datasets cannot be cached apart from "
                             f"other environments'; get it with pbrl_bench.environments()[name]")
    check_variant(env, variant)
    minari = _minari()
    ds_id = dataset_id(env.name, variant, seed, env.dataset_tag(variant))
    folder = data_dir() / ds_id
    if verify_dataset(folder) is None:
        return minari.load_dataset(ds_id)
    with _build_lock(ds_id):
        problem = verify_dataset(folder)  # another process may have built it meanwhile
        if problem is None:
            return minari.load_dataset(ds_id)
        if folder.exists():
            log.warning("dataset %s: %s; rebuilding it", ds_id, problem)
        shutil.rmtree(folder, ignore_errors=True)
        log.info("building dataset %s in %s", ds_id, data_dir())
        try:
            episodes = env.generate_episodes(variant, seed)
        except PbrlBenchError:
            raise
        except Exception as exc:  # a plugin refusing the variant or seed: bad input, one line
            raise PbrlBenchError(f"environment {env.name!r} cannot build dataset {variant!r} (seed {seed}): "
                                 f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None
        gym_env = env.make()
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", category=UserWarning, module="minari")
                dataset = minari.create_dataset_from_buffers(
                    dataset_id=ds_id,
                    buffer=episodes,
                    env=gym_env,
                    algorithm_name=f"{env.name} behaviour policy '{variant}'",
                    author="pbrl-bench",
                    description=f"Locally generated offline dataset {variant!r} of {env.name} "
                    f"(seed {seed}) for pbrl-bench.",
                    data_format="hdf5",
                )
        finally:
            gym_env.close()
        files = {str(p.relative_to(folder)): sha256_file(p) for p in sorted(folder.rglob("*")) if p.is_file()}
        partial = folder / f"{COMPLETE}.partial"
        partial.write_text(json.dumps({**stamp(), "files": files}, indent=1) + "\n")
        os.replace(partial, folder / COMPLETE)
    return dataset


def verify_dataset(folder: Path) -> str | None:
    """What is wrong with a dataset folder (one phrase), or ``None`` when every file hashes as its
    :data:`COMPLETE` record says."""
    if not folder.is_dir():
        return "missing"
    try:
        record = json.loads((folder / COMPLETE).read_text())
    except FileNotFoundError:
        return "incomplete (its build was interrupted)"
    except ValueError:
        record = None
    if not isinstance(record, dict) or not isinstance(record.get("files"), dict):
        return "no content hashes (written by an older version)"
    written = {k: record.get(k) for k in stamp()}
    if written != stamp():
        return f"written by {written}, this is {stamp()}"
    present = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and p.name != COMPLETE}
    odd = sorted(present ^ set(record["files"]))
    if odd:
        return f"files differ from its record (missing or extra: {', '.join(odd)})"
    for name, digest in record["files"].items():
        if sha256_file(folder / name) != digest:
            return f"{name}: content hash differs (truncated or corrupted)"
    return None


@contextlib.contextmanager
def _build_lock(ds_id: str):
    """An exclusive ``flock`` per dataset under ``<data dir>/locks`` (released when the holder dies)."""
    path = data_dir() / "locks" / f"{ds_id.rpartition('/')[2]}.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def load_offline(env: Environment, variant: str, seed: int) -> Trajectories:
    """The reward-free offline trajectories of a dataset, padded to ``env.horizon``.

    This is the only place a dataset is read: rewards are dropped here and
    never copied into what plugins receive. The padded arrays are cached under
    ``<data dir>/trajectories``, keyed by the dataset's :data:`COMPLETE` record (the hash of
    every file), the horizon and the observation key, so the trials of a dataset convert its
    episodes once (Sepsis: 10,000 episodes, about 20 CPU s) and a rebuilt or edited dataset
    is converted again. The cache is a fit cache (:func:`~pbrl_bench.models.cache.load_cached`):
    one that fails a check is reported, deleted and written again.
    """
    dataset = ensure_dataset(env, variant, seed)
    ds_id = dataset_id(env.name, variant, seed, env.dataset_tag(variant))
    record = (data_dir() / ds_id / COMPLETE).read_bytes()
    key = hashlib.sha1(record + json.dumps([env.horizon, env.observation_key]).encode()).hexdigest()[:16]
    path = data_dir() / "trajectories" / f"{ds_id.rpartition('/')[2]}-{key}.pt"
    cached = load_cached(path)
    if cached is not None:
        observations, actions, lengths = (tensor.numpy() for tensor in cached)
        return Trajectories(observations, actions, lengths, "offline")
    offline = episodes_to_trajectories(dataset.iterate_episodes(), env.horizon, env.observation_key)
    import torch  # here, not at the top: checking a suite's dataset variants needs no torch

    try:
        arrays = [torch.from_numpy(a) for a in (offline.observations, offline.actions, offline.lengths)]
    except TypeError:  # a dtype torch has no tensor for (a plugin's own observations): not cached
        return offline
    save_atomically(arrays, path)
    return offline


def episodes_to_trajectories(episodes, horizon: int, observation_key: str | None = None) -> Trajectories:
    """Minari episodes (anything with ``observations`` and ``actions``) -> padded batch.

    observation_key: for ``Dict`` observations, the entry to keep.
    """
    observations, actions, lengths = [], [], []
    for episode in episodes:
        obs = episode.observations
        obs = np.asarray(obs[observation_key] if observation_key is not None else obs)
        act = np.asarray(episode.actions)
        n = min(len(act), horizon)
        obs, act = obs[: n + 1], act[:n]
        pad = horizon - n
        observations.append(np.concatenate([obs, np.repeat(obs[-1:], pad, axis=0)]))
        actions.append(np.concatenate([act, np.repeat(act[-1:], pad, axis=0)]) if pad else act)
        lengths.append(n)
    return Trajectories(
        np.stack(observations), np.stack(actions), np.asarray(lengths), "offline"
    )
