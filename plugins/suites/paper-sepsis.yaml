name: paper-sepsis
description: Paper protocol (Table 2) on the Sepsis simulator - 6 seeds, batches of 100 evaluated every 50 queries, exact DP learner, under bradley-terry and deterministic.
seeds: 6
labellers:
  - bradley-terry
  - deterministic
eval_pairs: 50
learner: tabular-dp
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
  - pbop
experiments:
  - env: sepsis
    budget: 1000
