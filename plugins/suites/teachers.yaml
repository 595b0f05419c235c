name: teachers
description: Robustness to imperfect teachers - the offline strategies on Gridworld and Star MDP under B-Pref's six teacher presets, 4 seeds.
seeds: 4
learner: tabular-dp
strategies:
  - sim-oprl
  - oprl-uncertainty
  - oprl-uniform
labellers:
  - teacher/oracle
  - teacher/noisy
  - teacher/mistake
  - teacher/skip
  - teacher/myopic
  - teacher/equal
experiments:
  - env: star-mdp
    budget: 40
  - env: gridworld
    budget: 80
