"""Sim-OPRL (paper Algorithm 3): queries over rollouts simulated in the learned model.

For every reward member ``R_i`` a policy optimal in ``T_hat`` for
``R_i − λ_T·u_T`` (the near-optimal set ``Π_offline``); ``n_rollouts`` rollouts
of each in the learned model; each query is the cross-policy pair of largest preference
uncertainty ``u_P`` (its reason for the pair).

Under the ``selection`` reading ``per-query`` (the default; the paper's algorithm, whose
batches only save model refits) every query of a batch gets fresh rollouts, the models fixed
within the batch, and a pair whose contents were already chosen in the batch is not chosen
again; under ``per-batch`` one simulation serves the batch, its ``n_pairs`` pairs of largest
``u_P``.

``candidate_start``: where a member's first candidate policy starts (``fresh``, the default, or
``final``: a warm start from the final policy as last optimised, for learners whose fresh runs are
costly; ``ElicitationContext.candidate_policies``).
"""

from __future__ import annotations

import numpy as np

from pbrl_bench import (
    CANDIDATE_STARTS,
    ElicitationContext,
    ElicitationStrategy,
    Objective,
    PbrlBenchError,
    PreferencePairs,
)
from pbrl_bench_plugins.strategies.pairing import (
    content_key,
    cross_group_pairs,
    distinct_content_pairs,
    most_uncertain,
    pair_up,
    policy_rollout_pool,
    with_uncertainty,
)


class SimOPRL(ElicitationStrategy):
    """Pessimistic in transitions, optimistic (max u_P) in preferences."""

    online = False
    rollout_pessimism = True
    optimism = True
    output_pessimism = True

    def __init__(self, n_rollouts: int = 10, candidate_start: str = "fresh"):
        if candidate_start not in CANDIDATE_STARTS:
            raise PbrlBenchError(f"candidate_start must be one of {', '.join(CANDIDATE_STARTS)}, "
                                 f"got {candidate_start!r}")
        self.n_rollouts, self.candidate_start = n_rollouts, candidate_start

    def transition_coef(self, context: ElicitationContext) -> float:
        return -context.lambda_T if self.rollout_pessimism else 0.0

    def rollouts(self, context: ElicitationContext, policies):
        return [context.simulate(policy, self.n_rollouts) for policy in policies]

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        policies = context.candidate_policies(self.transition_coef(context), start=self.candidate_start)
        if context.selection == "per-batch":
            return self._choose(context, policies, n_pairs, set())
        asked: set[frozenset[bytes]] = set()
        return PreferencePairs.concatenate([self._choose(context, policies, 1, asked) for _ in range(n_pairs)])

    def _choose(self, context: ElicitationContext, policies, n_pairs: int,
                asked: set[frozenset[bytes]]) -> PreferencePairs:
        """``n_pairs`` pairs from fresh rollouts of ``policies``, none of whose contents is in
        ``asked`` (unless every candidate's is); the chosen contents are added to ``asked``."""
        pool, groups = policy_rollout_pool(self.rollouts(context, policies))
        candidates = distinct_content_pairs(pool, cross_group_pairs(groups))
        if asked:
            fresh = np.array([frozenset((content_key(pool, i), content_key(pool, j))) not in asked
                              for i, j in candidates], bool)
            candidates = candidates[fresh] if fresh.any() else candidates
        if len(candidates) == 0:
            candidates = cross_group_pairs(groups)
        if self.optimism:
            chosen = most_uncertain(context, pool, candidates, n_pairs)
        else:
            take = min(n_pairs, len(candidates))
            chosen = candidates[context.rng.choice(len(candidates), size=take, replace=False)]
        if len(chosen) < n_pairs:
            extra = candidates[context.rng.choice(len(candidates), size=n_pairs - len(chosen))]
            chosen = np.concatenate([chosen, extra])
        asked.update(frozenset((content_key(pool, i), content_key(pool, j))) for i, j in chosen)
        pairs = pair_up(pool, chosen)
        return with_uncertainty(context, pairs) if self.optimism else pairs

    def final_objective(self, context: ElicitationContext) -> Objective:
        if self.output_pessimism:
            return context.pessimistic_objective()
        return context.pessimistic_objective(lambda_R=0.0, lambda_T=0.0)


class SimOPRLNoOutputPessimism(SimOPRL):
    """Ablation: the final policy maximises ``R_hat`` in ``T_hat`` with no penalties."""

    output_pessimism = False


class SimOPRLNoRolloutPessimism(SimOPRL):
    """Ablation: ``Π_offline`` is built without the ``−λ_T·u_T`` penalty."""

    rollout_pessimism = False


class SimOPRLNoOptimism(SimOPRL):
    """Ablation: a uniformly random cross-policy pair instead of the max-u_P one."""

    optimism = False
