name: paper-tabular
description: Paper protocol (Table 2) on Star MDP and Gridworld - 6 seeds, batches of 4.
seeds: 6
labeller: bradley-terry
learner: tabular-dp
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
  - pbop
experiments:
  - env: star-mdp
    budget: 60
  - env: gridworld
    budget: 160
