"""Elicitation-strategy plugins (paper Section 5.3, Appendix C)."""

from pbrl_bench import hookimpl
from pbrl_bench_plugins.strategies.oprl import OPRLUncertainty, OPRLUniform
from pbrl_bench_plugins.strategies.pbop import PbOP
from pbrl_bench_plugins.strategies.sim_oprl import (
    SimOPRL,
    SimOPRLNoOptimism,
    SimOPRLNoOutputPessimism,
    SimOPRLNoRolloutPessimism,
)


@hookimpl
def pbrl_bench_strategies():
    return {
        "oprl-uniform": OPRLUniform,
        "oprl-uncertainty": OPRLUncertainty,
        "sim-oprl": SimOPRL,
        "sim-oprl/no-output-pessimism": SimOPRLNoOutputPessimism,
        "sim-oprl/no-rollout-pessimism": SimOPRLNoRolloutPessimism,
        "sim-oprl/no-optimism": SimOPRLNoOptimism,
        "pbop": PbOP,
    }
