"""One experiment: trial configs and their defaults, suites, datasets, the oracle, evaluation
and the elicitation loop."""
