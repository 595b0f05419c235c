name: paper-sepsis
description: Paper protocol (Table 2) on the Sepsis simulator - 6 seeds, batches of 100, exact DP learner.
seeds: 6
labeller: bradley-terry
learner: tabular-dp
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
  - pbop
experiments:
  - env: sepsis
    budget: 1000
