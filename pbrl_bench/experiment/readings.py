"""Readings: the named choices a trial makes where the paper is silent or ambiguous.

Each reading has a name and a tuple of values, its default first. The harness's own readings
are :data:`HARNESS_READINGS`; an environment adds its own (``Environment.readings``). A trial
names the values it wants in ``TrialConfig.readings``; every other reading keeps its default.
The default of each is chosen by one rule (docs/algorithms.md, "Readings"): the reading under
which the paper's own baselines can do what the paper reports.
"""

from __future__ import annotations

from collections.abc import Mapping

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.oracle import CUTS

HARNESS_READINGS: dict[str, tuple[str, ...]] = {"oracle_cut": CUTS, "selection": ("per-query", "per-batch")}
"""``oracle_cut``: how far the oracle scores a queried trajectory. ``true-end``: as generated, up
to its first step at which the true environment ends; ``feasible``: also cut before its first
step the true dynamics could not take (the harness's reading before). ``selection``
(``ElicitationContext.selection``): a strategy that simulates draws fresh rollouts for each
query of a batch (``per-query``, the paper's algorithm) or one simulation per batch
(``per-batch``, the harness's reading before). docs/algorithms.md, "Readings and choices"."""


HARNESS_BEFORE = {"oracle_cut": "feasible", "selection": "per-batch"}
"""What the harness did before curves recorded readings (before there was a ``readings``
column): every trial of that time ran under these (see :func:`as_recorded`)."""
HARNESS_UNRECORDED = {"selection": "per-query"}
"""A harness reading named after curves began to record readings -> what a curve that records
readings but not this one ran under (``selection`` was first Sim-OPRL's parameter, default
``per-query``)."""


def offered(env: type[Environment] | Environment) -> dict[str, tuple[str, ...]]:
    """Every reading a trial on ``env`` has -> its values, the default first, sorted by name."""
    return dict(sorted({**HARNESS_READINGS, **env.readings}.items()))


def before(env: type[Environment] | Environment, recorded: bool = False) -> dict[str, str]:
    """Every reading of ``env`` -> what a trial whose record does not name it ran under: before
    curves recorded readings (``recorded`` false: :data:`HARNESS_BEFORE`), or after, for a reading
    named since (:data:`HARNESS_UNRECORDED`); an environment's reading added since it existed,
    ``Environment.readings_before``; any other, its default."""
    was = {**(HARNESS_UNRECORDED if recorded else HARNESS_BEFORE), **env.readings_before}
    return {name: was.get(name, values[0]) for name, values in offered(env).items()}


def as_recorded(recorded: Mapping[str, str] | None, env: type[Environment] | Environment,
                used: frozenset[str] | None = None) -> dict[str, str]:
    """The readings a finished trial ran under: those its record names (``recorded``, the curves'
    ``readings`` column parsed; ``None`` for a record written before readings existed), and for
    each reading it does not name, what the harness did then (:func:`before`). So an archive keeps
    meaning what it ran, whatever defaults the code has since. ``used``: the harness readings the
    trial's strategy can depend on (``ElicitationStrategy.readings_used``; ``None``: all); the
    others did not change the trial, so it counts under their defaults."""
    defaults = {name: values[0] for name, values in offered(env).items()}
    then = {k: v if k not in HARNESS_READINGS or used is None or k in used else defaults[k]
            for k, v in before(env, recorded is not None).items()}
    return {**then, **{k: v for k, v in (recorded or {}).items() if k in offered(env)}}


def overrides_of(readings: Mapping[str, str], env: type[Environment] | Environment) -> dict[str, str]:
    """The part of ``readings`` that is not ``env``'s default: what ``TrialConfig.readings`` holds."""
    return {k: v for k, v in sorted(readings.items()) if k in offered(env) and offered(env)[k][0] != v}


def resolve_readings(chosen: Mapping[str, str], env: Environment) -> dict[str, str]:
    """Every reading of a trial on ``env`` -> its value (``chosen``, else the default), sorted by
    name; the environment's part applied to ``env`` (:meth:`Environment.use_readings`). One-line
    error on a name neither the harness nor ``env`` offers, or a value it does not allow."""
    offers = offered(env)
    for name, value in chosen.items():
        if name not in offers:
            raise PbrlBenchError(f"unknown reading {name!r} for environment {env.name!r}; "
                                 f"readings: {', '.join(offers)}")
        if value not in offers[name]:
            where = f" of environment {env.name!r}" if name in env.readings else ""
            raise PbrlBenchError(f"reading {name!r}{where} must be one of {', '.join(offers[name])}, "
                                 f"got {value!r}")
    env.use_readings({k: v for k, v in chosen.items() if k in env.readings})
    return {name: chosen.get(name, values[0]) for name, values in offers.items()}


def describe(readings: Mapping[str, str]) -> str:
    """``{"oracle_cut": "true-end", ...}`` -> ``"oracle_cut=true-end, ..."`` (a curve's column)."""
    return ", ".join(f"{k}={v}" for k, v in sorted(readings.items()))


def parse(described: str) -> dict[str, str]:
    """``"oracle_cut=feasible, reward=state-entered"`` -> its mapping (inverse of :func:`describe`)."""
    return dict(part.split("=", 1) for part in described.split(", ") if "=" in part)
