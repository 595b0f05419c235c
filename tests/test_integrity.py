"""What users must be able to trust: plugins never see a reward or (offline) the true env."""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch

import pbrl_bench
from pbrl_bench import (
    ElicitationContext,
    Environment,
    OnlineContext,
    TabularMDP,
    Trajectories,
)
from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import ensure_dataset, load_offline

ENVS = pbrl_bench.environments()
STRATEGIES = pbrl_bench.strategies()
FIRST_PARTY = {
    name: info.factory
    for name, info in registry.registry()["strategy"].items()
    if info.distribution == "pbrl-bench"
}
GROUND_TRUTH = (gym.Env, Environment, TabularMDP)


# ------------------------------------------------------------------ (a) no reward field


@pytest.mark.parametrize("name", ["star-mdp", "gridworld"])
def test_offline_trajectories_carry_no_reward(name):
    data = load_offline(ENVS[name], "paper", 0)
    assert isinstance(data, Trajectories)
    assert not any("reward" in f.name for f in dataclasses.fields(data))
    assert not any("reward" in key for key in vars(data))
    assert not hasattr(data, "rewards") and not hasattr(data, "reward")
    # ... while the stored dataset does have them: the loader dropped them.
    stored = next(ensure_dataset(ENVS[name], "paper", 0).iterate_episodes())
    assert len(stored.rewards) == len(stored.actions)


# -------------------------------------------- (b) garbage stored rewards change nothing


def _garbage_rewards(original):
    def generate_episodes(self, variant, seed):
        rng = np.random.default_rng(12345)
        return [
            dataclasses.replace(ep, rewards=list(rng.normal(0, 1000, len(ep.rewards))))
            for ep in original(self, variant, seed)
        ]

    return generate_episodes


@pytest.mark.parametrize("strategy", ["oprl-uniform", "oprl-uncertainty", "sim-oprl", "pbop"])
def test_stored_rewards_do_not_influence_a_trial(strategy, tmp_path, monkeypatch):
    config = dict(env="star-mdp", strategy=strategy, budget=8, seed=1)
    normal_dir = tmp_path / "normal"
    normal_curve = pbrl_bench.run_trial(config, trial_dir=normal_dir)

    env_class = registry.get("environment", "star-mdp").factory
    monkeypatch.setattr(env_class, "generate_episodes",
                        _garbage_rewards(env_class.generate_episodes))
    monkeypatch.setenv("PBRL_BENCH_DATA", str(tmp_path / "garbage-data"))
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "garbage-data"))
    garbage_dir = tmp_path / "garbage"
    garbage_curve = pbrl_bench.run_trial(config, trial_dir=garbage_dir)

    # the dataset the second trial read really holds garbage rewards ...
    env = registry.environment("star-mdp")
    for episode in ensure_dataset(env, "paper", 1).iterate_episodes():
        obs, actions = episode.observations, episode.actions
        true = env.reward(obs[:-1], actions, obs[1:])
        assert not np.allclose(episode.rewards, true)
    assert any((tmp_path / "garbage-data").rglob("*.hdf5"))
    # ... and nothing downstream noticed
    pd.testing.assert_frame_equal(normal_curve, garbage_curve, check_exact=True)
    assert (normal_dir / "queries.jsonl").read_text() == (garbage_dir / "queries.jsonl").read_text()


# ------------------------------------------------------- (c) who sees the true env


def test_only_pbop_is_online_among_first_party_strategies():
    assert {name for name, factory in FIRST_PARTY.items() if factory.online} == {"pbop"}
    assert all(isinstance(factory.online, bool) for factory in FIRST_PARTY.values())


_OPAQUE = (str, bytes, int, float, complex, bool, type(None), np.ndarray, np.generic,
           torch.Tensor, np.random.Generator, type, types.ModuleType, types.FunctionType,
           types.BuiltinFunctionType, types.BuiltinMethodType)


def reachable(
    obj, path: str = "context", seen: set[int] | None = None
) -> Iterator[tuple[str, object]]:
    """Every (path, object) reachable from ``obj`` through attributes (``vars``), dict
    values, list/tuple/set items and bound methods' ``__self__`` (closures are not walked)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    yield path, obj
    if isinstance(obj, GROUND_TRUTH) or isinstance(obj, _OPAQUE):
        return
    if isinstance(obj, types.MethodType):
        yield from reachable(obj.__self__, f"{path}.__self__", seen)
        return
    if isinstance(obj, dict):
        children = [(f"{path}[{k!r}]", v) for k, v in obj.items()]
    elif isinstance(obj, (list, tuple, set, frozenset)):
        children = [(f"{path}[{i}]", v) for i, v in enumerate(obj)]
    else:
        try:
            attrs = vars(obj)
        except TypeError:
            attrs = {}
        children = [(f"{path}.{k}", v) for k, v in attrs.items()]
    for child_path, child in children:
        yield from reachable(child, child_path, seen)


def ground_truth_in(context) -> list[str]:
    return [path for path, obj in reachable(context) if isinstance(obj, GROUND_TRUTH)]


@pytest.mark.parametrize("name", sorted(FIRST_PARTY))
def test_contexts_handed_to_strategies(name, monkeypatch):
    factory = FIRST_PARTY[name]
    seen: list[tuple[type, list[str]]] = []
    original = factory.select

    def select(self, context, n_pairs):
        seen.append((type(context), ground_truth_in(context)))
        return original(self, context, n_pairs)

    monkeypatch.setattr(factory, "select", select)
    pbrl_bench.run_trial(dict(env="star-mdp", strategy=name, budget=4, batch_size=2))
    assert len(seen) == 2
    for context_type, leaks in seen:
        if factory.online:
            assert issubclass(context_type, OnlineContext)
            assert "context.env" in leaks  # the walker does find the true env when it is there
        else:
            assert issubclass(context_type, ElicitationContext) and not issubclass(context_type, OnlineContext)
            assert leaks == [], f"{name} can reach ground truth through {leaks}"


def test_walker_finds_ground_truth_hidden_in_attributes():
    env = ENVS["star-mdp"]

    class Holder:
        def __init__(self):
            self.stuff = {"deep": [None, (1, env.tabular_mdp())]}
            self.method = env.features  # a bound method of the environment

    leaks = ground_truth_in(Holder())
    assert "context.stuff['deep'][1][1]" in leaks
    assert "context.method.__self__" in leaks
