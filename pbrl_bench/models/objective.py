"""Building a learned model's objective: ``LearnedModel.objective``'s signature written once
(:class:`ObjectiveRecipe`), and the step-by-step form models sampled one step at a time share."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pbrl_bench.api.model import Featurizer
from pbrl_bench.api.objective import Objective, ObjectiveTerms, RewardModel, TrueReward
from pbrl_bench.models.uncertainty import reward_uncertainty


class ObjectiveRecipe:
    """A learned model's ``objective(rewards, member, lambda_R, transition_coef, base)``: the
    arguments gathered into :class:`~pbrl_bench.ObjectiveTerms` and handed to the model's
    :meth:`objective_of`, the one method a model family writes."""

    def objective(
        self,
        rewards: RewardModel | None = None,
        member: int | None = None,
        lambda_R: float = 0.0,
        transition_coef: float = 0.0,
        base: TrueReward | None = None,
    ) -> Objective:
        """``R + transition_coef·u_T − lambda_R·u_R``, where R is member ``member`` of ``rewards``
        (their mean when None) or the true reward ``base``, in the form the model's learners use."""
        return self.objective_of(ObjectiveTerms(member, lambda_R, transition_coef, base, rewards))

    def objective_of(self, terms: ObjectiveTerms) -> Objective:
        """The objective paying ``terms``."""
        raise NotImplementedError(f"{type(self).__name__} does not say how to build an objective (objective_of)")


def learned_reward(terms: ObjectiveTerms, members: np.ndarray) -> np.ndarray:
    """Member rewards (E, ...) -> ``R_member`` (or the mean) ``− lambda_R·u_R``, shape (...)."""
    value = members.mean(axis=0) if terms.member is None else members[terms.member]
    if terms.lambda_R:
        value = value - terms.lambda_R * reward_uncertainty(members)
    return value


def step_objective(terms: ObjectiveTerms, featurize: Featurizer,
                   u_T: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Objective:
    """The objective of ``terms`` evaluated step by step: ``fn(obs, actions, next_obs, t)`` (N,),
    with the learned rewards on ``featurize(obs, actions, next_obs)`` and ``u_T(obs, actions)``."""

    def fn(obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        if terms.base is not None:
            value = np.asarray(terms.base.step(obs, actions, next_obs, t), dtype=float)
        else:
            assert terms.rewards is not None
            value = learned_reward(terms, terms.rewards.step_rewards(featurize(obs, actions, next_obs)))
        if terms.transition_coef:
            value = value + terms.transition_coef * u_T(obs, actions)
        return value

    return Objective(fn=fn, terms=terms)
