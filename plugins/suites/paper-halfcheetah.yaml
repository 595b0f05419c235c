name: paper-halfcheetah
description: Paper protocol (Tables 3-4) on HalfCheetah - datasets random, medium, medium-expert; 50-step segment queries in batches of 10, budget 50, td3-bc (alpha per dataset, docs/algorithms.md), D4RL-normalised scores; 6 seeds (78 trials; --dry-run --workers 2 says 12.2 h, but from sb3-sac's recorded trial times; td3-bc's step rates give about 24 h on 2 free cores, Sim-OPRL and PbOP most of it, docs/environments.md).
seeds: 6
labeller: bradley-terry
learner: td3-bc
batch_size: 10
strategies:
  - oprl-uniform
  - oprl-uncertainty
  - sim-oprl
experiments:
  - env: halfcheetah
    dataset: random
    budget: 50
    learner_params: {alpha: 10.0}
    strategies:
      - oprl-uniform
      - oprl-uncertainty
      - sim-oprl
      - pbop
  - env: halfcheetah
    dataset: medium
    budget: 50
    learner_params: {alpha: 2.5}
  - env: halfcheetah
    dataset: medium-expert
    budget: 50
    learner_params: {alpha: 2.5}
