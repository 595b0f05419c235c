"""The learned model of an enumerable environment (Discrete observations and actions)."""

from __future__ import annotations

import numpy as np

from pbrl_bench import EnumerableTableModel, Featurizer
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble


class EnsembleMeanModel(EnumerableTableModel):
    """The member mean of a fitted :class:`TabularTransitionEnsemble` as ``T_hat``;
    ``u_T`` (S, A) = ``r_max`` × max pairwise L1 distance of the members' P(· | s, a).

    unseen: ``"max"`` gives an action the data never took in a state where it did act
    the largest ``u_T`` an L1 distance allows, ``2·r_max`` (members that happen to agree
    off the data say nothing about it, and the planner can take a tried action there
    instead); states the data never acted in keep the members' disagreement, since every
    action there is untried. ``"disagreement"`` keeps the members' disagreement everywhere.
    ``ensemble`` is kept (PbOP's refits continue from it)."""

    def __init__(self, ensemble: TabularTransitionEnsemble, horizon: int, r_max: float, featurize: Featurizer,
                 feature_of: str, unseen: str = "max"):
        u_T = r_max * ensemble.disagreement_
        if unseen == "max":
            untried = (ensemble.visits_ == 0) & (ensemble.visits_.sum(axis=1, keepdims=True) > 0)
            u_T = np.where(untried, 2.0 * r_max, u_T)
        super().__init__(ensemble.mean_, ensemble.init_, ensemble.terminal_, u_T, horizon, featurize, feature_of)
        self.ensemble, self.r_max, self.unseen = ensemble, r_max, unseen
