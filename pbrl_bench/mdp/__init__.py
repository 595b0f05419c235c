"""Exact finite-horizon MDP utilities: tabular MDPs and planning, the one tabular gym env, the
base class of enumerable environments, inverse-CDF sampling and the one rollout loop."""
