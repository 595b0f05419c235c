"""``tabular-dp``: exact finite-horizon backward induction in the learned tabular model."""

from __future__ import annotations

from pbrl_bench import Objective, PbrlBenchError, Policy, PolicyLearner, TabularPolicy
from pbrl_bench.tabular import backward_induction, greedy_probs


class TabularDP(PolicyLearner):
    """Time-dependent greedy policy (ties to the lowest action); ignores ``warm_start``."""

    name = "tabular-dp"

    def optimize(self, model, objective: Objective, warm_start: Policy | None = None, seed: int = 0) -> Policy:
        if not hasattr(model, "as_mdp") or objective.table is None:
            raise PbrlBenchError("tabular-dp needs a tabular learned model and an (S, A) objective table")
        mdp = model.as_mdp(objective)
        actions, _ = backward_induction(mdp.P, mdp.expected_reward(), mdp.horizon, mdp.terminal)
        return TabularPolicy(greedy_probs(actions, mdp.n_actions))
