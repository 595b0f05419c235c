"""Trial configurations: frozen, validated, round-tripping to YAML-friendly dicts."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from pbrl_bench.api.errors import PbrlBenchError

TRIAL_KINDS = ("elicitation", "references")
TERMINATIONS = ("end", "absorb")
"""How the learned side reads an episode's end: ``end`` (nothing accrues after it) or ``absorb``
(its end state loops to the horizon; docs/algorithms.md, "Termination")."""
REFERENCE_ROWS = ("pi-star", "pi-star-offline", "random", "pessimism-only")


def check_positive_int(name: str, value: Any) -> int:
    """``value`` as a positive int, or a one-line error naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, str) and value.strip().lstrip("+").isdigit():
            value = int(value)
        else:
            raise PbrlBenchError(f"{name} must be a positive integer, got {value!r}")
    if value <= 0:
        raise PbrlBenchError(f"{name} must be a positive integer, got {value!r}")
    return value


@dataclass(frozen=True)
class TrialConfig:
    """One trial: (env, dataset, strategy, labeller, learner, seed, hyper-parameters).

    ``None`` fields take the environment's default (``Environment.defaults``), else the
    harness default (:mod:`pbrl_bench.experiment.defaults`).
    ``count_skips``: whether a query the labeller skips counts against ``budget`` (harness
    default true, as B-Pref; when false ``N_p`` counts answered queries only).
    ``kind="references"`` computes the ``pi-star``, ``pi-star-offline``, ``random`` and
    ``pessimism-only`` rows of (env, dataset, seed) instead of running a strategy.
    """

    env: str
    strategy: str
    budget: int
    seed: int = 0
    dataset: str = "paper"
    labeller: str | None = None
    learner: str | None = None
    kind: str = "elicitation"
    batch_size: int | None = None
    lambda_T: float | None = None
    lambda_R: float | None = None
    transition_model: str | None = None
    reward_model: str | None = None
    termination: str | None = None
    eval_every: int = 1
    eval_pairs: int | None = None
    count_skips: bool | None = None
    strategy_params: dict[str, Any] = field(default_factory=dict)
    labeller_params: dict[str, Any] = field(default_factory=dict)
    learner_params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_positive_int("budget", self.budget)
        check_positive_int("eval_every", self.eval_every)
        if self.eval_pairs is not None:
            check_positive_int("eval_pairs", self.eval_pairs)
            if self.eval_every != 1:
                raise PbrlBenchError("set eval_every (rounds) or eval_pairs (queries), not both")
        if self.batch_size is not None:
            check_positive_int("batch_size", self.batch_size)
        if self.termination is not None and self.termination not in TERMINATIONS:
            raise PbrlBenchError(f"termination must be one of {', '.join(TERMINATIONS)}, got {self.termination!r}")
        if self.count_skips is not None and not isinstance(self.count_skips, bool):
            raise PbrlBenchError(f"count_skips must be true or false, got {self.count_skips!r}")
        if self.kind not in TRIAL_KINDS:
            raise PbrlBenchError(f"kind must be one of {', '.join(TRIAL_KINDS)}, got {self.kind!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise PbrlBenchError(f"seed must be a non-negative integer, got {self.seed!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrialConfig:
        return cls(**data)

    @property
    def trial_id(self) -> str:
        """A readable id, unique within a run: names, seed and a hash of the whole config."""
        digest = hashlib.sha1(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
        names = [self.strategy] + ([self.labeller] if self.labeller else [])
        readable = "_".join(name.replace("/", "~") for name in names)
        return f"{self.env}_{self.dataset}_{readable}_seed{self.seed}_{digest}"
