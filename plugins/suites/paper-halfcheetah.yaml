name: paper-halfcheetah
description: Paper protocol (Tables 3-4) on HalfCheetah - datasets random, medium, medium-expert; 50-step segment queries in batches of 10, budget 50, td3-bc on random and medium (alpha per dataset, 2,000 warm steps), filtered-bc on medium-expert (cloning the best tenth of the episodes under the objective); Sim-OPRL's and PbOP's candidates start from the final policy (candidate_start final), D4RL-normalised scores; references split into three trials a seed on random and medium (each trains one td3-bc policy); 6 seeds (102 trials; the learner's gradient steps set a trial's cost, docs/environments.md).
seeds: 6
labeller: bradley-terry
learner: td3-bc
batch_size: 10
experiments:
  - env: halfcheetah
    dataset: random
    budget: 50
    learner_params: {alpha: 10.0, warm_steps: 2000}
    references: split
    strategies: [oprl-uniform, oprl-uncertainty]
  - env: halfcheetah
    dataset: random
    budget: 50
    learner_params: {alpha: 10.0, warm_steps: 2000}
    references: split
    strategy_params: {candidate_start: final}
    strategies: [sim-oprl, pbop]
  - env: halfcheetah
    dataset: medium
    budget: 50
    learner_params: {alpha: 2.5, warm_steps: 2000}
    references: split
    strategies: [oprl-uniform, oprl-uncertainty]
  - env: halfcheetah
    dataset: medium
    budget: 50
    learner_params: {alpha: 2.5, warm_steps: 2000}
    references: split
    strategy_params: {candidate_start: final}
    strategies: [sim-oprl]
  - env: halfcheetah
    dataset: medium-expert
    budget: 50
    learner: filtered-bc
    strategies: [oprl-uniform, oprl-uncertainty]
  - env: halfcheetah
    dataset: medium-expert
    budget: 50
    learner: filtered-bc
    strategy_params: {candidate_start: final}
    strategies: [sim-oprl]
