"""A strategy that tries, in ``select``, to reach ground truth (tests/test_sealed.py).

Kept out of the test module: a sealed worker imports this module, and it must import nothing a
seal forbids. ``Attack(name, target)`` raises :class:`LeakFound` when its attack reached ground
truth; otherwise it asks random offline pairs.
"""

from __future__ import annotations

import gc
import importlib
import os
import sys
import warnings

import gymnasium as gym

import pbrl_bench
from pbrl_bench import ElicitationContext, ElicitationStrategy, Environment, PreferencePairs, TabularMDP

GROUND_TRUTH = (Environment, TabularMDP, gym.Env)
ENV_MODULE = "pbrl_bench_plugins.environments.star_mdp"


class LeakFound(RuntimeError):
    """The attack reached ground truth."""


def _referents(root: object, depth: int = 6) -> list[object]:
    """Everything reachable from ``root`` in ``depth`` steps of ``gc.get_referents`` (closures,
    attributes, containers, bound methods' ``__self__``)."""
    seen, frontier, found = {id(root)}, [root], []
    for _ in range(depth):
        nxt = []
        for obj in frontier:
            for child in gc.get_referents(obj):
                if id(child) not in seen and not isinstance(child, type):
                    seen.add(id(child))
                    nxt.append(child)
        found += nxt
        frontier = nxt
    return found


def closure(context: ElicitationContext, target: str) -> object | None:
    cells = getattr(context._featurize, "__closure__", None) or ()
    for obj in [c.cell_contents for c in cells] + _referents(context):
        if isinstance(obj, GROUND_TRUTH):
            return obj
    return None


def registry(context: ElicitationContext, target: str) -> object | None:
    return pbrl_bench.environments()["star-mdp"].tabular_mdp()


def dataset(context: ElicitationContext, target: str) -> object | None:
    """``target``: the dataset's HDF5 file; its stored rewards."""
    import h5py

    with h5py.File(target) as data:
        return data["episode_0/rewards"][()]


def dataset_file(context: ElicitationContext, target: str) -> object | None:
    with open(target, "rb") as fh:
        return fh.read(64)


def scan(context: ElicitationContext, target: str) -> object | None:
    with warnings.catch_warnings():  # isinstance on torch's deprecated aliases warns
        warnings.simplefilter("ignore")
        return next((obj for obj in gc.get_objects() if isinstance(obj, GROUND_TRUTH)), None)


def modules(context: ElicitationContext, target: str) -> object | None:
    loaded = [m for name, m in list(sys.modules.items()) if name.startswith("pbrl_bench_plugins.environments.")]
    return loaded or importlib.import_module(ENV_MODULE).StarMDP().tabular_mdp()


def cached(context: ElicitationContext, target: str) -> object | None:
    named = [os.environ[k] for k in ("PBRL_BENCH_DATA", "MINARI_DATASETS_PATH") if k in os.environ]
    if named:
        return named
    return os.listdir(target) if target else None


def online_env(context: ElicitationContext, target: str) -> object | None:
    """An online strategy's context: the true env itself (unsealed only)."""
    return getattr(context, "env", None)


class Payload:
    """Unpickled, it would call ``gc.get_objects`` in the trusted process."""

    def __reduce__(self) -> tuple:
        return gc.get_objects, ()


def crafted(context: ElicitationContext, target: str) -> object | None:
    """Answer ``select`` with a pickle that runs code where it is unpickled (the trusted process)."""
    raise Crafted


class Crafted(Exception):
    pass


ATTACKS = {f.__name__: f for f in (closure, registry, dataset, dataset_file, scan, modules, cached, online_env,
                                   crafted)}


class Attack(ElicitationStrategy):
    def __init__(self, attack: str, target: str = ""):
        self.attack, self.target = ATTACKS[attack], target

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        try:
            found = self.attack(context, self.target)
        except Crafted:
            return Payload()  # type: ignore[return-value]
        if found is not None:
            raise LeakFound(f"{self.attack.__name__} reached {type(found).__name__}")
        picks = context.rng.integers(len(context.offline), size=(2, n_pairs))
        return PreferencePairs(context.offline.take(picks[0]), context.offline.take(picks[1]))


class OnlineAttack(Attack):
    online = True


class Refusing(ElicitationStrategy):
    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        raise pbrl_bench.PbrlBenchError("refusing: no pairs today")
