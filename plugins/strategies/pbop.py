"""PbOP (Chen et al. 2022, as implemented in the paper's Appendix C): online.

As Sim-OPRL, but the candidate policies are optimistic in transitions
(``R_i + λ_T·u_T``) and rolled out in the **true** environment; once the batch is
labelled (``observe``), all of its rollouts (every query's, under the ``selection`` reading
``per-query``) join the transition data and the transition model is refit on the offline data
plus every rollout so far.

``bonus``: the coefficient of the ``u_T`` bonus; by default (``None``) the trial's
``λ_T``, the paper's reading. A separate value leaves the final policy's pessimism alone.
"""

from __future__ import annotations

import numpy as np

from pbrl_bench import OnlineContext, PbrlBenchError, PreferencePairs, Trajectories
from pbrl_bench_plugins.strategies.sim_oprl import SimOPRL


class PbOP(SimOPRL):
    online = True
    readings_used = frozenset({"selection"})  # true-environment rollouts are never cut

    def __init__(self, n_rollouts: int = 10, bonus: float | None = None, candidate_start: str = "fresh"):
        super().__init__(n_rollouts, candidate_start)
        if bonus is not None and (isinstance(bonus, bool) or not isinstance(bonus, (int, float))
                                  or not 0 <= bonus < float("inf")):
            raise PbrlBenchError(f"bonus must be a finite number >= 0 or left out, got {bonus!r}")
        self.bonus = bonus

    def transition_coef(self, context: OnlineContext) -> float:
        return context.lambda_T if self.bonus is None else float(self.bonus)

    def rollouts(self, context: OnlineContext, policies) -> list[Trajectories]:
        return [context.rollout(policy, self.n_rollouts) for policy in policies]

    def observe(self, context: OnlineContext, pairs: PreferencePairs, labels: np.ndarray) -> None:
        context.add_experience()  # the batch's rollouts join the data (after its first labelled part: no refit)
