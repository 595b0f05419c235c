"""The contracts plugins implement: environments, strategies and their contexts, labellers,
learners, learned models and model families, policies, trajectories, errors, the hooks and the
registry that finds the plugins.
Importing this package pulls in no torch, Ray or plugin module."""
