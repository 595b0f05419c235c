"""Trial defaults, in one place: a trial's setting, else its environment's ``defaults`` (an
:class:`~pbrl_bench.EnvironmentDefaults`), else these.

The harness-wide values are the paper's tabular settings. Plugin names
(``transition_model``, ``labeller``, ``learner``) have no harness-wide value:
every environment names its own, so no core module names a first-party plugin.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError

HARNESS_DEFAULTS: dict[str, Any] = {
    "batch_size": 4, "lambda_T": 0.5, "lambda_R": 0.1, "reward_model": "mlp", "termination": "end",
    "count_skips": True,
}
"""Used where neither the trial nor the environment sets a value."""


@dataclass(frozen=True)
class Settings:
    """A trial's resolved settings."""

    batch_size: int
    lambda_T: float
    lambda_R: float
    transition_model: str
    reward_model: str
    labeller: str
    learner: str
    termination: str
    count_skips: bool


def setting(name: str, value: Any, env: Environment) -> Any:
    """``value`` when given, else the environment's default, else the harness default."""
    if value is not None:
        return value
    given = {} if env.defaults is None else env.defaults.given()
    if name in given:
        return given[name]
    if name in HARNESS_DEFAULTS:
        return HARNESS_DEFAULTS[name]
    raise PbrlBenchError(f"environment {env.name!r} names no default {name}; set {name} in the trial or suite")


def resolve(config: Any, env: Environment) -> Settings:
    """The :class:`Settings` of a trial config (any object with the ``Settings`` fields)."""
    return Settings(**{name: setting(name, getattr(config, name), env) for name in Settings.__dataclass_fields__})
