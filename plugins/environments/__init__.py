"""Environment plugins (each module is imported only when its environment is used)."""

from pbrl_bench import hookimpl


@hookimpl
def pbrl_bench_environments():
    return {
        "star-mdp": "pbrl_bench_plugins.environments.star_mdp:StarMDP",
        "gridworld": "pbrl_bench_plugins.environments.gridworld:Gridworld",
        "sepsis": "pbrl_bench_plugins.environments.sepsis:Sepsis",
        "minigrid-fourrooms": "pbrl_bench_plugins.environments.minigrid_fourrooms:MiniGridFourRooms",
        "halfcheetah": "pbrl_bench_plugins.environments.halfcheetah.environment:HalfCheetah",
    }
