"""The two reference values that fix the 0–100 score, and the names of the reference rows."""

from __future__ import annotations

from dataclasses import dataclass

REFERENCE_ROWS = ("pi-star", "pi-star-offline", "random", "pessimism-only", "zero-reward")
"""The rows a ``references`` trial writes to ``curves.csv``, in its ``strategy`` column."""
REFERENCES = "references"
"""The kind of trial that computes the reference rows; its ``trials.csv`` row names it as its
strategy."""
REFERENCE_PARTS: dict[str, tuple[str, ...]] = {
    "pi-star-offline": ("pi-star", "pi-star-offline", "random"),
    "pessimism-only": ("pessimism-only",),
    "zero-reward": ("zero-reward",),
}
"""A split references trial (suite field ``references: split``) is one of these, named in its
``strategy`` field: each trains one policy, and the first also writes the two rows that need
none; together they write every row of :data:`REFERENCE_ROWS` (a whole one, strategy
``references``, writes them all)."""
RESERVED_STRATEGY_NAMES = (*REFERENCE_ROWS, REFERENCES)
"""Names no strategy plugin may take: on a board a strategy of that name would be read as a
reference row (or its trial as a references trial)."""


@dataclass(frozen=True)
class ReferenceValues:
    """True values of the uniform policy (score 0) and of the optimal policy (score 100)."""

    random: float
    optimal: float

    def score(self, value: float) -> float:
        """``100 · (V − V_random) / (V* − V_random)``."""
        return 100.0 * (value - self.random) / (self.optimal - self.random)
