"""B-Pref's simulated teachers (Lee et al., *B-Pref: Benchmarking Preference-Based RL*, 2021).

A teacher judges each pair by its true per-step rewards ``r1, r2`` (H,) and returns
``R = Σ_t r_t``, in this order:

1. **skip** (``skip`` = δ_skip): both returns at most the skip threshold -> no label;
2. **equal** (``equal`` = δ_equal): ``|R1 − R2|`` below the equal threshold -> 0.5;
3. otherwise a choice on the *myopic* returns ``R^γ = Σ_t γ^(H−1−t)·r_t`` (decision ``t``
   counted from 0, ``H`` the environment's horizon, so the last decision weighs 1):
   ``β = ∞`` prefers the larger ``R^γ`` (an exact tie is 0.5), a finite ``β`` samples
   ``P(first) = σ(β·(R1^γ − R2^γ))`` (Bradley–Terry);
4. **mistake** (``mistake`` = ε): the choice is flipped with probability ε.

Steps 1–2 look at the undiscounted returns and override 3–4, as in B-Pref. The thresholds
are relative to the environment's return scale ``[V_random, V*]`` (the values of the
uniform-random and the optimal policy, the 0 and 100 of the score): skip when both
``(R − V_random)/(V* − V_random) ≤ δ_skip``, equal when ``|R1 − R2| < δ_equal·(V* − V_random)``.
``beta_units="return"`` is B-Pref's β per unit of return; ``"range"`` reads β per return range,
``σ(β·(R1^γ − R2^γ)/(V* − V_random))``, so the same β is equally noisy on every environment.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np

from pbrl_bench import EQUAL, SKIP, Labeller, PbrlBenchError, Queries

BETA_UNITS = ("return", "range")


def p_first(beta: float, difference: np.ndarray) -> np.ndarray:
    """Bradley–Terry ``σ(β·(R1 − R2))`` of return differences (N,), computed as a tanh."""
    return 0.5 * (1.0 + np.tanh(0.5 * beta * difference))


def _number(name: str, value: Any, low: float, high: float, allowed: str, low_open: bool = False) -> float:
    """``value`` as a float in [low, high] (``(low, high]`` with ``low_open``), or a one-line error."""
    if isinstance(value, str) and value.strip().lower() in ("inf", "infinity", ".inf"):
        value = math.inf
    if isinstance(value, bool) or not isinstance(value, Real) or math.isnan(value) \
            or not (low < value if low_open else low <= value) or value > high:
        raise PbrlBenchError(f"bpref {name} must be {allowed}, got {value!r}")
    return float(value)


class BPref(Labeller):
    """B-Pref's teacher with rationality ``beta`` (β, ``inf`` = deterministic), myopia ``gamma``
    (γ in (0, 1]), mistake probability ``mistake`` (ε in [0, 1]), skip threshold ``skip``
    (δ_skip, a fraction of the return range above ``V_random``; ``None`` never skips) and equal
    threshold ``equal`` (δ_equal ≥ 0, a fraction of the return range); see the module docstring.

    Each call draws two uniforms per query from the oracle's generator (the choice, then the
    mistake), whatever the parameters, so teachers differing in one knob see the same draws.
    """

    def __init__(self, beta: float | str = math.inf, gamma: float = 1.0, mistake: float = 0.0,
                 skip: float | None = None, equal: float = 0.0, beta_units: str = "return"):
        self.beta = _number("beta", beta, 0.0, math.inf, "a positive number or inf", low_open=True)
        self.gamma = _number("gamma", gamma, 0.0, 1.0, "in (0, 1]", low_open=True)
        self.mistake = _number("mistake", mistake, 0.0, 1.0, "a probability in [0, 1]")
        self.skip = None if skip is None else _number("skip", skip, -math.inf, math.inf,
                                                      "a number (a fraction of the return range) or null")
        self.equal = _number("equal", equal, 0.0, math.inf, "a non-negative fraction of the return range")
        if beta_units not in BETA_UNITS:
            raise PbrlBenchError(f"bpref beta_units must be one of {', '.join(BETA_UNITS)}, got {beta_units!r}")
        self.beta_units = beta_units

    def answer(self, queries: Queries, rng: np.random.Generator) -> np.ndarray:
        """-> (N,) labels in {0, 0.5, 1, NaN (skip)} of ``queries`` (per-step rewards (N, 2, H))."""
        span = queries.return_range
        if not span > 0:
            raise PbrlBenchError(f"bpref needs the optimal policy's value above the random policy's, "
                                 f"got {queries.optimal_return!r} <= {queries.random_return!r}")
        steps = np.asarray(queries.step_rewards, dtype=float)
        n, horizon = len(queries), steps.shape[-1]
        choice, flip = rng.random(n), rng.random(n)
        returns = queries.returns
        myopic = (steps * self.gamma ** np.arange(horizon - 1, -1, -1.0)).sum(axis=-1)
        difference = myopic[:, 0] - myopic[:, 1]
        if math.isinf(self.beta):
            labels = np.where(difference > 0, 1.0, np.where(difference < 0, 0.0, EQUAL))
        else:
            beta = self.beta / span if self.beta_units == "range" else self.beta
            labels = (choice < p_first(beta, difference)).astype(float)
        mistaken = flip < self.mistake
        labels[mistaken] = 1.0 - labels[mistaken]
        labels[np.abs(returns[:, 0] - returns[:, 1]) < self.equal * span] = EQUAL
        if self.skip is not None:
            labels[(queries.normalised(returns) <= self.skip).all(axis=1)] = SKIP
        return labels


def preset(name: str, summary: str, **fixed: Any) -> type[BPref]:
    """A :class:`BPref` subclass whose defaults are ``fixed`` (other parameters may still be given)."""

    def __init__(self, **params: Any) -> None:
        BPref.__init__(self, **{**fixed, **params})

    return type(name, (BPref,), {"__init__": __init__, "__doc__": f"B-Pref's {summary} teacher: {fixed}.",
                                 "__module__": __name__, "preset": fixed})


PRESETS = {
    "teacher/oracle": preset("OracleTeacher", "perfectly rational", beta=math.inf),
    "teacher/noisy": preset("NoisyTeacher", "noisy (Bradley–Terry, β per unit of return)", beta=1.0),
    "teacher/mistake": preset("MistakeTeacher", "mistaken", mistake=0.1),
    "teacher/skip": preset("SkipTeacher", "skipping", skip=0.1),
    "teacher/myopic": preset("MyopicTeacher", "myopic", gamma=0.9),
    "teacher/equal": preset("EqualTeacher", "equal-when-close", equal=0.1),
}
"""B-Pref's six teachers: every knob at its neutral value (β = ∞, γ = 1, ε = 0, no skip,
δ_equal = 0) but the one named."""
