name: paper-tabular
description: Paper protocol (Table 2) on Star MDP and Gridworld - 20 seeds, batches of 4, under bradley-terry and deterministic.
seeds: 20
labellers:
  - bradley-terry
  - deterministic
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
