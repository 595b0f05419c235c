"""Transition and reward ensembles shared by every strategy (torch, CPU)."""

from pbrl_bench.models.reward import RewardEnsemble
from pbrl_bench.models.transition import TabularTransitionEnsemble

__all__ = ["RewardEnsemble", "TabularTransitionEnsemble"]
