"""The learned model of an enumerable environment (Discrete observations and actions)."""

from __future__ import annotations

import numpy as np

from pbrl_bench import Featurizer, TableModel
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble

UNSEEN = ("max", "disagreement")


class TabularModel(TableModel):
    """The member mean of a fitted :class:`TabularTransitionEnsemble` as ``T_hat``;
    ``u_T`` (S, A) = ``r_max`` × max pairwise L1 distance of the members' P(· | s, a).

    unseen: ``"max"`` gives an (s, a) the data never took the largest ``u_T`` an L1
    distance allows, ``2·r_max`` (members that happen to agree off the data say nothing
    about it); ``"disagreement"`` keeps the members' disagreement there too.
    ``ensemble`` is kept (PbOP's refits continue from it)."""

    def __init__(self, ensemble: TabularTransitionEnsemble, horizon: int, r_max: float, featurize: Featurizer,
                 feature_of: str, unseen: str = "max"):
        u_T = r_max * ensemble.disagreement_
        if unseen == "max":
            u_T = np.where(ensemble.visits_ == 0, 2.0 * r_max, u_T)
        super().__init__(ensemble.mean_, ensemble.init_, ensemble.terminal_, u_T, horizon, featurize, feature_of)
        self.ensemble, self.r_max, self.unseen = ensemble, r_max, unseen
