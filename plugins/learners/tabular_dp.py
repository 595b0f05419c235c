"""``tabular-dp``: exact finite-horizon backward induction in the learned tabular model."""

from __future__ import annotations

from pbrl_bench import (
    EnumerableModel,
    LearnedModel,
    Objective,
    Policy,
    PolicyLearner,
    optimal_policy_of,
)


class TabularDP(PolicyLearner):
    """Time-dependent greedy policy (ties to the lowest action); ignores ``warm_start``."""

    supported_models = (EnumerableModel,)
    warm_start_kept = True  # ignores warm_start

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        self.check_model(model)
        assert isinstance(model, EnumerableModel)
        return optimal_policy_of(model.as_mdp(objective))
