name: ablations
description: Paper Fig. 2 - Star MDP, Sim-OPRL and its three ablations beside OPRL and PbOP, 20 seeds.
seeds: 20
labeller: bradley-terry
learner: tabular-dp
strategies:
  - sim-oprl
  - sim-oprl/no-output-pessimism
  - sim-oprl/no-rollout-pessimism
  - sim-oprl/no-optimism
  - oprl-uniform
  - oprl-uncertainty
  - pbop
experiments:
  - env: star-mdp
    budget: 40
