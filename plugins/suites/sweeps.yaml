name: sweeps
description: Paper Fig. 3 - Star MDP N_p to epsilon against dataset size (3a) and dataset optimality (3b), 6 seeds.
seeds: 6
labeller: bradley-terry
learner: tabular-dp
budget: 40
strategies:
  - sim-oprl
  - oprl-uncertainty
experiments:
  - {env: star-mdp, dataset: size-5}
  - {env: star-mdp, dataset: size-10}
  - {env: star-mdp, dataset: size-20}
  - {env: star-mdp, dataset: size-40}
  - {env: star-mdp, dataset: size-100}
  - {env: star-mdp, dataset: size-200}
  - {env: star-mdp, dataset: size-500}
  - {env: star-mdp, dataset: mix-1}
  - {env: star-mdp, dataset: mix-0.5}
  - {env: star-mdp, dataset: mix-0.25}
  - {env: star-mdp, dataset: mix-0.1}
  - {env: star-mdp, dataset: mix-0.05}
  - {env: star-mdp, dataset: mix-0}
