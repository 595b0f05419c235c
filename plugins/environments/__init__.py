"""Environment plugins."""

from pbrl_bench import hookimpl
from pbrl_bench_plugins.environments.gridworld import Gridworld
from pbrl_bench_plugins.environments.minigrid_fourrooms import MiniGridFourRooms
from pbrl_bench_plugins.environments.sepsis import Sepsis
from pbrl_bench_plugins.environments.star_mdp import StarMDP


@hookimpl
def pbrl_bench_environments():
    return {StarMDP.name: StarMDP, Gridworld.name: Gridworld, Sepsis.name: Sepsis,
            MiniGridFourRooms.name: MiniGridFourRooms}
