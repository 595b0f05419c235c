"""PbOP (Chen et al. 2022, as implemented in the paper's Appendix C): online.

As Sim-OPRL, but the candidate policies are optimistic in transitions
(``R_i + λ_T·u_T``) and rolled out in the **true** environment; all of the
round's rollouts then join the transition data and the transition model is
refit on the offline data plus every rollout so far.
"""

from __future__ import annotations

from pbrl_bench import OnlineContext, PreferencePairs, Trajectories
from pbrl_bench_plugins.strategies.sim_oprl import SimOPRL


class PbOP(SimOPRL):
    online = True

    def transition_coef(self, context: OnlineContext) -> float:
        return context.lambda_T

    def rollouts(self, context: OnlineContext, policies) -> list[Trajectories]:
        self._round_rollouts = [context.rollout(policy, self.n_rollouts) for policy in policies]
        return self._round_rollouts

    def select(self, context: OnlineContext, n_pairs: int) -> PreferencePairs:
        pairs = super().select(context, n_pairs)
        context.add_experience(Trajectories.concatenate(self._round_rollouts))
        return pairs
