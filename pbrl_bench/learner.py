"""The policy-learner contract."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

from pbrl_bench.objective import Objective
from pbrl_bench.policy import Policy


class PolicyLearner(ABC):
    """Optimises a policy inside a learned model for a given objective.

    ``model`` is a learned model (``pbrl_bench.models.TabularModel`` for
    enumerable environments); ``objective`` the penalised learned reward.
    ``warm_start`` is this learner's previous policy for the same role, which
    iterative learners may continue from. Never sees the true environment.
    """

    name: str = ""

    @abstractmethod
    def optimize(
        self,
        model: Any,
        objective: Objective,
        warm_start: Policy | None = None,
        seed: int = 0,
    ) -> Policy:
        """Return a policy maximising ``objective`` in ``model`` over its horizon."""
