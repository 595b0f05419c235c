"""Offline datasets: built locally as Minari datasets, cached, loaded reward-free."""

from __future__ import annotations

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

log = logging.getLogger(__name__)
COMPLETE = "pbrl-bench-complete"
"""Marker written once a dataset is fully built; a folder without it is rebuilt."""


def data_dir() -> Path:
    """Root of the dataset cache: ``PBRL_BENCH_DATA``, else ``MINARI_DATASETS_PATH``,
    else ``~/.cache/pbrl-bench/datasets``."""
    root = os.environ.get("PBRL_BENCH_DATA") or os.environ.get("MINARI_DATASETS_PATH")
    return Path(root or Path.home() / ".cache" / "pbrl-bench" / "datasets").expanduser()


def dataset_id(env_name: str, variant: str, seed: int) -> str:
    """Minari id of one generated dataset, e.g. ``pbrl-bench/star-mdp-paper-seed0-v0``.

    Names pass through :func:`~pbrl_bench.experiment.config.file_name` (Minari ids allow only
    letters, digits, ``-`` and ``_``), so ``mix-0.25`` is stored as ``mix-0-25-7f651068``.
    """
    return f"pbrl-bench/{file_name(env_name)}-{file_name(variant)}-seed{seed}-v0"


def check_variant(env: Environment, variant: str) -> None:
    """Raise a one-line error when ``env`` cannot build dataset ``variant``."""
    allowed = env.dataset_variants
    if variant in allowed or any(a.endswith("*") and variant.startswith(a[:-1]) for a in allowed):
        return
    raise PbrlBenchError(
        f"unknown dataset {variant!r} for environment {env.name!r}; allowed: {', '.join(allowed)}"
    )


def _minari():
    os.environ["MINARI_DATASETS_PATH"] = str(data_dir())
    import minari

    return minari


def ensure_dataset(env: Environment, variant: str, seed: int):
    """The cached Minari dataset for (env, variant, seed), generated if missing."""
    check_variant(env, variant)
    minari = _minari()
    ds_id = dataset_id(env.name, variant, seed)
    folder = data_dir() / ds_id
    if (folder / COMPLETE).exists():
        return minari.load_dataset(ds_id)
    shutil.rmtree(folder, ignore_errors=True)  # what an interrupted build left
    log.info("building dataset %s in %s", ds_id, data_dir())
    episodes = env.generate_episodes(variant, seed)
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
    (folder / COMPLETE).touch()
    return dataset


def load_offline(env: Environment, variant: str, seed: int) -> Trajectories:
    """The reward-free offline trajectories of a dataset, padded to ``env.horizon``.

    This is the only place a dataset is read: rewards are dropped here and
    never copied into what plugins receive.
    """
    dataset = ensure_dataset(env, variant, seed)
    return episodes_to_trajectories(dataset.iterate_episodes(), env.horizon, env.observation_key)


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
