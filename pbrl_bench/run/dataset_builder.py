"""Builds datasets in a process of its own, for :func:`pbrl_bench.run.runner.prepare_datasets`.

    python -m pbrl_bench.run.dataset_builder '[["halfcheetah", "medium", 2, "{}"], ...]'

A key is (env, dataset, seed, readings as JSON). Bad input is one ``pbrl-bench: error:`` line on
stderr and exit status 2. A module of its own, started with ``-m``, so that building in parallel
never re-runs the caller's main script (as a ``spawn`` pool would) and never imports Ray.
"""

from __future__ import annotations

import json
import sys

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.datasets import ensure_dataset
from pbrl_bench.experiment.readings import resolve_readings

Key = tuple[str, str, int, str]


def dataset_env(key: Key) -> Environment:
    """The environment of a key, its readings applied."""
    env = registry.environment(key[0])
    resolve_readings(json.loads(key[3]), env)
    return env


def build_dataset(key: Key) -> None:
    """Build (or load) the dataset of one key."""
    ensure_dataset(dataset_env(key), key[1], key[2])


def main(argv: list[str]) -> int:
    try:
        for env_name, variant, seed, readings in json.loads(argv[0]):
            build_dataset((env_name, variant, seed, readings))
    except PbrlBenchError as exc:
        print(f"pbrl-bench: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
