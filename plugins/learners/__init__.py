"""Policy-learner plugins."""

from pbrl_bench import hookimpl
from pbrl_bench_plugins.learners.tabular_dp import TabularDP


@hookimpl
def pbrl_bench_learners():
    return {"tabular-dp": TabularDP}
