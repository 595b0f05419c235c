name: sensitivity
description: >-
  One knob at a time around the paper's settings (first experiment of each environment):
  lambda_T, lambda_R, the labeller, and per environment the reward model (Gridworld) or the
  reading of termination (Sepsis) - Sim-OPRL, OPRL-uncertainty and PbOP, 6 seeds.
seeds: 6
labeller: bradley-terry
strategies:
  - sim-oprl
  - oprl-uncertainty
  - pbop
experiments:
  # Gridworld: paper lambda_T 0.5, lambda_R 0.1, batches of 4
  - {env: gridworld, budget: 160}
  - {env: gridworld, budget: 160, lambda_T: 0.1}
  - {env: gridworld, budget: 160, lambda_T: 1.0}
  - {env: gridworld, budget: 160, lambda_T: 2.0}
  - {env: gridworld, budget: 160, lambda_R: 0.0}
  - {env: gridworld, budget: 160, lambda_R: 1.0}
  - {env: gridworld, budget: 160, labeller: deterministic}
  - {env: gridworld, budget: 160, reward_model: linear}
  # Sepsis: paper lambda_T 1, lambda_R 1, batches of 100
  - {env: sepsis, budget: 500}
  - {env: sepsis, budget: 500, lambda_T: 0.1}
  - {env: sepsis, budget: 500, lambda_T: 0.5}
  - {env: sepsis, budget: 500, lambda_T: 2.0}
  - {env: sepsis, budget: 500, lambda_R: 0.0}
  - {env: sepsis, budget: 500, lambda_R: 0.1}
  - {env: sepsis, budget: 500, labeller: deterministic}
  - {env: sepsis, budget: 500, termination: absorb}
  # MiniGrid-FourRooms (d4rl): lambda_T 1, lambda_R 0.1 (ours: the paper gives none), batches of 10
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100}
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100, lambda_T: 0.1}
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100, lambda_T: 0.5}
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100, lambda_T: 2.0}
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100, lambda_R: 0.0}
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100, lambda_R: 1.0}
  - {env: minigrid-fourrooms, dataset: d4rl, budget: 100, labeller: deterministic}
