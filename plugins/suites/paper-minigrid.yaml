name: paper-minigrid
description: Paper protocol (Table 2) on MiniGrid-FourRooms, dataset d4rl - 6 seeds, batches of 10, DP in the learned model's mode, under bradley-terry and deterministic.
seeds: 6
labellers:
  - bradley-terry
  - deterministic
learner: factored-dp
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
  - pbop
experiments:
  - env: minigrid-fourrooms
    dataset: d4rl
    budget: 100
