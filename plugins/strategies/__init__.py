"""Elicitation-strategy plugins (paper Section 5.3, Appendix C)."""

from pbrl_bench import hookimpl


@hookimpl
def pbrl_bench_strategies():
    return {
        "oprl-uniform": "pbrl_bench_plugins.strategies.oprl:OPRLUniform",
        "oprl-uncertainty": "pbrl_bench_plugins.strategies.oprl:OPRLUncertainty",
        "sim-oprl": "pbrl_bench_plugins.strategies.sim_oprl:SimOPRL",
        "sim-oprl/no-output-pessimism": "pbrl_bench_plugins.strategies.sim_oprl:SimOPRLNoOutputPessimism",
        "sim-oprl/no-rollout-pessimism": "pbrl_bench_plugins.strategies.sim_oprl:SimOPRLNoRolloutPessimism",
        "sim-oprl/no-optimism": "pbrl_bench_plugins.strategies.sim_oprl:SimOPRLNoOptimism",
        "pbop": "pbrl_bench_plugins.strategies.pbop:PbOP",
    }
