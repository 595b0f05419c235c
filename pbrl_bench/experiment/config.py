"""Trial configurations: frozen, validated, round-tripping to YAML-friendly dicts."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from dataclasses import dataclass, field
from typing import Any

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.references import REFERENCE_PARTS, REFERENCES

TRIAL_KINDS = ("elicitation", REFERENCES)
TERMINATIONS = ("end", "absorb")
"""How the learned side reads an episode's end: ``end`` (nothing accrues after it) or ``absorb``
(its end state loops to the horizon; docs/algorithms.md, "Termination")."""
_FILE_SAFE = re.compile(r"[A-Za-z0-9_-]+")


def file_name(name: str) -> str:
    """``name`` (of a plugin or a dataset variant) as it appears in file names, trial ids and
    dataset ids: unchanged when it is only ASCII letters, digits, ``-`` and ``_``; otherwise each run
    of other characters becomes ``-`` and 8 hex digits of the name's SHA-1 are appended, so two names
    never share a file (``mix-0.25`` -> ``mix-0-25-7f651068``)."""
    if _FILE_SAFE.fullmatch(name):
        return name
    readable = re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "name"
    return f"{readable}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"


MAX_COUNT = 10**7
"""Largest budget, batch size, evaluation interval or seed count a trial or suite may ask for."""


def check_positive_int(name: str, value: Any, maximum: int = MAX_COUNT, minimum: int = 1) -> int:
    """``value`` (an int, or its digits) as an int in ``minimum..maximum``, or a one-line error
    naming ``name``."""
    what = "a positive integer" if minimum == 1 else f"an integer from {minimum}"
    if isinstance(value, bool) or not isinstance(value, int):
        digits = value.strip().lstrip("+") if isinstance(value, str) else ""
        if digits.isascii() and digits.isdigit() and len(digits) < 20:
            value = int(value)
        else:
            raise PbrlBenchError(f"{name} must be {what}, got {_short(value)}")
    if not minimum <= value <= maximum:
        raise PbrlBenchError(f"{name} must be {what} up to {maximum}, got {_short(value)}")
    return value


def _short(value: Any) -> str:
    """``repr(value)`` cut to 60 characters, so an error stays one readable line."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _check_type(name: str, value: Any, allowed: tuple[type, ...], what: str) -> None:
    if isinstance(value, bool) and bool not in allowed or not isinstance(value, allowed):
        raise PbrlBenchError(f"{name} must be {what}, got {_short(value)} ({type(value).__name__})")


DEFAULT_DATASET = "paper"
"""The dataset variant of a trial (or suite experiment) that names none."""


@dataclass(frozen=True)
class TrialConfig:
    """One trial: (env, dataset, strategy, labeller, learner, seed, hyper-parameters).

    ``None`` fields take the environment's default (``Environment.defaults``), else the
    harness default (:mod:`pbrl_bench.experiment.defaults`).
    ``count_skips``: whether a query the labeller skips counts against ``budget`` (harness
    default true, as B-Pref; when false ``N_p`` counts answered queries only).
    ``readings``: a value for some of the named readings (:mod:`pbrl_bench.experiment.readings`;
    the others keep their defaults), e.g. ``{"oracle_cut": "feasible"}``.
    ``kind="references"`` computes the ``pi-star``, ``pi-star-offline``, ``random``,
    ``pessimism-only`` and ``zero-reward`` rows of (env, dataset, seed) instead of running a strategy
    (strategy ``references``), or one part of them (strategy ``pi-star-offline``, ``pessimism-only``
    or ``zero-reward``: :data:`~pbrl_bench.api.references.REFERENCE_PARTS`).
    """

    env: str
    strategy: str
    budget: int
    seed: int = 0
    dataset: str = DEFAULT_DATASET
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
    readings: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("env", "strategy", "dataset"):
            _check_type(name, getattr(self, name), (str,), "a name (a string)")
        for name in ("labeller", "learner", "transition_model", "reward_model"):
            _check_type(name, getattr(self, name), (str, type(None)), "a name (a string) or left out")
        for name in ("budget", "eval_every", "eval_pairs", "batch_size"):  # digit strings become ints
            if name in ("budget", "eval_every") or getattr(self, name) is not None:
                object.__setattr__(self, name, check_positive_int(name, getattr(self, name)))
        if self.eval_pairs is not None and self.eval_every != 1:
            raise PbrlBenchError("set eval_every (rounds) or eval_pairs (queries), not both")
        if self.termination is not None and self.termination not in TERMINATIONS:
            raise PbrlBenchError(f"termination must be one of {', '.join(TERMINATIONS)}, got {self.termination!r}")
        if self.count_skips is not None and not isinstance(self.count_skips, bool):
            raise PbrlBenchError(f"count_skips must be true or false, got {self.count_skips!r}")
        if self.kind not in TRIAL_KINDS:
            raise PbrlBenchError(f"kind must be one of {', '.join(TRIAL_KINDS)}, got {_short(self.kind)}")
        if self.kind == REFERENCES and self.strategy not in (REFERENCES, *REFERENCE_PARTS):
            raise PbrlBenchError(f"a references trial's strategy must be one of {REFERENCES}, "
                                 f"{', '.join(REFERENCE_PARTS)}, got {_short(self.strategy)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**32:
            raise PbrlBenchError(f"seed must be an integer in 0..2**32-1, got {_short(self.seed)}")
        for name in ("lambda_T", "lambda_R"):
            value = getattr(self, name)
            _check_type(name, value, (int, float, type(None)), "a number >= 0 or left out")
            if value is not None and not 0 <= value < float("inf"):
                raise PbrlBenchError(f"{name} must be a finite number >= 0, got {_short(value)}")
        for name in ("strategy_params", "labeller_params", "learner_params"):
            value = getattr(self, name)
            _check_type(name, value, (dict,), "a mapping of keyword arguments")
            bad = [k for k in value if not isinstance(k, str) or not k.isidentifier()]
            if bad:
                raise PbrlBenchError(f"{name}: keys must be argument names, got {_short(bad[0])}")
        _check_type("readings", self.readings, (dict,), "a mapping of reading names to values")
        for key, value in self.readings.items():
            if not isinstance(key, str) or not key.isidentifier() or not isinstance(value, str):
                raise PbrlBenchError(f"readings: each must be name: value (strings), got {_short(key)}: "
                                     f"{_short(value)}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrialConfig:
        return cls(**data)

    @property
    def trial_id(self) -> str:
        """A readable id, unique within a run: names, seed and a hash of the whole config."""
        digest = hashlib.sha1(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
        names = [self.env, self.dataset, self.strategy] + ([self.labeller] if self.labeller else [])
        return f"{'_'.join(file_name(n) for n in names)}_seed{self.seed}_{digest}"
