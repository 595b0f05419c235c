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


def resolve_readings(chosen: Mapping[str, str], env: Environment) -> dict[str, str]:
    """Every reading of a trial on ``env`` -> its value (``chosen``, else the default), sorted by
    name; the environment's part applied to ``env`` (:meth:`Environment.use_readings`). One-line
    error on a name neither the harness nor ``env`` offers, or a value it does not allow."""
    offered = {**HARNESS_READINGS, **env.readings}
    for name, value in chosen.items():
        if name not in offered:
            raise PbrlBenchError(f"unknown reading {name!r} for environment {env.name!r}; "
                                 f"readings: {', '.join(sorted(offered))}")
        if value not in offered[name]:
            where = f" of environment {env.name!r}" if name in env.readings else ""
            raise PbrlBenchError(f"reading {name!r}{where} must be one of {', '.join(offered[name])}, "
                                 f"got {value!r}")
    env.use_readings({k: v for k, v in chosen.items() if k in env.readings})
    return {name: chosen.get(name, values[0]) for name, values in sorted(offered.items())}


def describe(readings: Mapping[str, str]) -> str:
    """``{"oracle_cut": "true-end", ...}`` -> ``"oracle_cut=true-end, ..."`` (a curve's column)."""
    return ", ".join(f"{k}={v}" for k, v in sorted(readings.items()))
