"""Policy-learner plugins."""

from pbrl_bench import hookimpl
from pbrl_bench_plugins.learners.factored_dp import FactoredDP
from pbrl_bench_plugins.learners.sb3_ppo import SB3PPO
from pbrl_bench_plugins.learners.tabular_dp import TabularDP


@hookimpl
def pbrl_bench_learners():
    return {"tabular-dp": TabularDP, "sb3-ppo": SB3PPO, "factored-dp": FactoredDP}
