name: smoke
description: Both tabular environments, every strategy, 2 seeds, small budgets (CI).
seeds: 2
labeller: bradley-terry
learner: tabular-dp
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
  - sim-oprl/no-output-pessimism
  - sim-oprl/no-rollout-pessimism
  - sim-oprl/no-optimism
  - pbop
experiments:
  - env: star-mdp
    budget: 12
  - env: gridworld
    budget: 16
