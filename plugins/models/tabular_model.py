"""The learned model of an enumerable environment (Discrete observations and actions)."""

from __future__ import annotations

from pbrl_bench import Featurizer, TableModel
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble


class TabularModel(TableModel):
    """The member mean of a fitted :class:`TabularTransitionEnsemble` as ``T_hat``;
    ``u_T`` (S, A) = ``r_max`` × max pairwise L1 distance of the members' P(· | s, a).
    ``ensemble`` is kept (PbOP's refits continue from it)."""

    def __init__(self, ensemble: TabularTransitionEnsemble, horizon: int, r_max: float, featurize: Featurizer,
                 feature_of: str):
        super().__init__(ensemble.mean_, ensemble.init_, ensemble.terminal_, r_max * ensemble.disagreement_,
                         horizon, featurize, feature_of)
        self.ensemble, self.r_max = ensemble, r_max
