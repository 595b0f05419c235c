"""The two reference values that fix the 0–100 score."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ReferenceValues:
    """True values of the uniform policy (score 0) and of the optimal policy (score 100)."""

    random: float
    optimal: float

    def score(self, value: float) -> float:
        """``100 · (V − V_random) / (V* − V_random)``."""
        return 100.0 * (value - self.random) / (self.optimal - self.random)
