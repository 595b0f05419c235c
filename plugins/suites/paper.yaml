name: paper
description: The whole paper - Table 2 (paper-tabular, paper-sepsis, paper-minigrid, paper-halfcheetah), Tables 3-4 (paper-halfcheetah), Fig. 2 (ablations) and Fig. 3 (sweeps), each as its own suite sets it; a trial two of them share runs once.
include:
  - paper-tabular
  - paper-sepsis
  - paper-minigrid
  - paper-halfcheetah
  - ablations
  - sweeps
