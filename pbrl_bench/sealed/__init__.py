"""Sealed mode: an offline strategy runs in a worker process that holds no ground truth
(docs/architecture.md, "Sealed mode")."""
