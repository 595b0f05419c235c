"""``factored-dp``: finite-horizon DP over the enumerated states of a factored learned model.

The states are the model's enumerated grid (every combination of the factor values seen in
the data); each (s, a) moves to its most likely next state under ``T_hat``
(the mode of the member-mean move distributions) and the episode ends there
with ``T_hat``'s end probability, so ``Q_t(s, a) = r_t(s, a) + (1 − p_end)·V_{t+1}(s')``.
For MiniGrid's deterministic dynamics the mode is what a well-fit model
predicts; where the model is unsure the ``u_T`` penalty of the objective
applies. Exact when ``T_hat`` is deterministic.
"""

from __future__ import annotations

import numpy as np

from pbrl_bench import FactoredModel, IndexedPolicy, LearnedModel, Objective, Policy, PolicyLearner


class FactoredDP(PolicyLearner):
    """Time-dependent greedy policy (ties to the lowest action); ignores ``warm_start``."""

    supported_models = (FactoredModel,)
    warm_start_kept = True  # ignores warm_start

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        self.check_model(model)
        assert isinstance(model, FactoredModel)
        nxt, end, reward_at = model.planning_tables(objective)
        S, A = nxt.shape
        keep = 1.0 - end.astype(np.float32)
        value = np.zeros(S + 1, np.float32)
        actions = np.zeros((model.horizon, S + 1), np.int8)
        for t in range(model.horizon - 1, -1, -1):
            q = reward_at(t).astype(np.float32) + keep * value[nxt]
            best = q.argmax(axis=1)
            actions[t, :S] = best
            value[:S] = np.take_along_axis(q, best[:, None], axis=1)[:, 0]
        return IndexedPolicy(actions, model.state_index)
