name: paper-halfcheetah
description: Paper protocol (Tables 3-4) on HalfCheetah - datasets random, medium, medium-expert; 50-step segment queries in batches of 10, budget 50, sb3-sac in the learned model, D4RL-normalised scores; 2 seeds (about 3 hours on 2 free cores; 6 seeds take about 9, docs/environments.md).
seeds: 2
labeller: bradley-terry
learner: sb3-sac
batch_size: 10
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
experiments:
  - env: halfcheetah
    dataset: random
    budget: 50
    strategies:
      - oprl-uniform
      - oprl-uncertainty
      - sim-oprl
      - pbop
  - env: halfcheetah
    dataset: medium
    budget: 50
  - env: halfcheetah
    dataset: medium-expert
    budget: 50
