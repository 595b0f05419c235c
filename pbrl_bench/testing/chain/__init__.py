"""The toy chain environment of the contract checks, in a package of its own: a sealed trial on it
seals this package whole, and the rest of :mod:`pbrl_bench.testing` (the toy learner a sealed worker
holds) stays importable there."""
