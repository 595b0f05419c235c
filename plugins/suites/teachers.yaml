name: teachers
description: Robustness to imperfect teachers - the four strategies on Gridworld and Star MDP under B-Pref's six teacher presets, 6 seeds.
seeds: 6
learner: tabular-dp
strategies:
  - sim-oprl
  - oprl-uncertainty
  - oprl-uniform
  - pbop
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
