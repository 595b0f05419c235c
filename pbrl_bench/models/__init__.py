"""Learned-model building blocks shared by the loop and model families: ensembles, the reward
ensemble, fit caches."""
