# The paper's numbers (Pace et al., ICLR 2025: Table 2, Tables 3-4, Figs. 1-3), as the paper gives
# them (mean ± 95% CI over 6 experiments, scores normalised to 0-100), and the direction of each
# claim. `pbrl-bench leaderboard RUN... --claims leaderboards/paper-claims.yaml --out leaderboards/paper`
# judges them on the run folders' curves (pbrl_bench/report/scoreboard.py says how).
# HalfCheetah's N_p claims appear twice: to within ε of 100 on D4RL's scale (np_to_eps), and to
# within ε of the seed's pi-star-offline (np_to_offline), the reading docs/environments.md discusses.
epsilon: 20
claims:
  # ---------------------------------------------------------------- Table 2: N_p to eps = 20
  - {section: Table 2, claim: "Star MDP: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 32 ± 4, OPRL-uncertainty 30 ± 4, Sim-OPRL 4 ± 2", page: paper-tabular.md}
  - {section: Table 2, claim: "Gridworld: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 105 ± 11, OPRL-uncertainty 66 ± 7, Sim-OPRL 49 ± 7", page: paper-tabular.md}
  - {section: Table 2, claim: "MiniGrid-FourRooms: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 92 ± 7, OPRL-uncertainty 53 ± 5, Sim-OPRL 41 ± 5", page: paper-minigrid.md}
  - {section: Table 2, claim: "HalfCheetah-Random: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 108 ± 9, OPRL-uncertainty 71 ± 8, Sim-OPRL 50 ± 10", page: paper-halfcheetah.md}
  - {section: Table 2, claim: "HalfCheetah-Random: Sim-OPRL needs fewer N_p than both OPRL variants, to within ε of π*_offline", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: np_to_offline,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 108 ± 9, OPRL-uncertainty 71 ± 8, Sim-OPRL 50 ± 10", page: paper-halfcheetah.md}
  - {section: Table 2, claim: "Sepsis: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform ✗, OPRL-uncertainty 642 ± 72, Sim-OPRL 225 ± 46", page: paper-sepsis.md}
  # ---------------------------------------------------------------- Fig. 1: PbOP faster still, Sim-OPRL higher
  - {section: Fig. 1, claim: "Star MDP: PbOP (online) needs fewer N_p than Sim-OPRL", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: np_to_eps, pairs: [[pbop, sim-oprl]],
     paper: "PbOP 4 ± 2, Sim-OPRL 4 ± 2", page: paper-tabular.md}
  - {section: Fig. 1, claim: "Gridworld: PbOP (online) needs fewer N_p than Sim-OPRL", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: np_to_eps, pairs: [[pbop, sim-oprl]],
     paper: "PbOP 32 ± 4, Sim-OPRL 49 ± 7", page: paper-tabular.md}
  - {section: Fig. 1, claim: "MiniGrid-FourRooms: PbOP (online) needs fewer N_p than Sim-OPRL", kind: ahead,
     suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: np_to_eps, pairs: [[pbop, sim-oprl]],
     paper: "PbOP 25 ± 3, Sim-OPRL 41 ± 5", page: paper-minigrid.md}
  - {section: Fig. 1, claim: "HalfCheetah-Random: PbOP (online) needs fewer N_p than Sim-OPRL", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: np_to_eps, pairs: [[pbop, sim-oprl]],
     paper: "PbOP 36 ± 3, Sim-OPRL 50 ± 10", page: paper-halfcheetah.md}
  - {section: Fig. 1, claim: "HalfCheetah-Random: PbOP (online) needs fewer N_p than Sim-OPRL, to within ε of π*_offline", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: np_to_offline, pairs: [[pbop, sim-oprl]],
     paper: "PbOP 36 ± 3, Sim-OPRL 50 ± 10", page: paper-halfcheetah.md}
  - {section: Fig. 1, claim: "Sepsis: PbOP (online) needs fewer N_p than Sim-OPRL", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: np_to_eps, pairs: [[pbop, sim-oprl]],
     paper: "PbOP 75 ± 11, Sim-OPRL 225 ± 46", page: paper-sepsis.md}
  - {section: Fig. 1, claim: "Star MDP: Sim-OPRL ends higher than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: final_score,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1 curves", page: paper-tabular.md}
  - {section: Fig. 1, claim: "Gridworld: Sim-OPRL ends higher than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: final_score,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1 curves", page: paper-tabular.md}
  - {section: Fig. 1, claim: "MiniGrid-FourRooms: Sim-OPRL ends higher than both OPRL variants", kind: ahead,
     suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: final_score,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1 curves", page: paper-minigrid.md}
  - {section: Fig. 1, claim: "Sepsis: Sim-OPRL ends higher than both OPRL variants", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: final_score,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1 curves", page: paper-sepsis.md}
  # ---------------------------------------------------------------- Tables 3-4: HalfCheetah datasets
  - {section: Table 3, claim: "HalfCheetah-Medium: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 63 ± 8, OPRL-uncertainty 49 ± 6, Sim-OPRL 36 ± 8", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah-Medium: Sim-OPRL needs fewer N_p than both OPRL variants, to within ε of π*_offline", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: np_to_offline,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 63 ± 8, OPRL-uncertainty 49 ± 6, Sim-OPRL 36 ± 8", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah-Medium-Expert: Sim-OPRL needs fewer N_p than both OPRL variants",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert, measure: np_to_eps,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 47 ± 8, OPRL-uncertainty 45 ± 6, Sim-OPRL 30 ± 8", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah-Medium-Expert: Sim-OPRL needs fewer N_p than both OPRL variants, to within ε of π*_offline",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert, measure: np_to_offline,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 47 ± 8, OPRL-uncertainty 45 ± 6, Sim-OPRL 30 ± 8", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Random at N_p = 30: Sim-OPRL scores higher than both OPRL variants",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: score@30,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 17 ± 7, OPRL-uncertainty 47 ± 10, Sim-OPRL 49 ± 9", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Medium at N_p = 30: Sim-OPRL scores higher than both OPRL variants",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: score@30,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 43 ± 6, OPRL-uncertainty 63 ± 6, Sim-OPRL 69 ± 7", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Medium-Expert at N_p = 30: Sim-OPRL scores higher than both OPRL variants",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert, measure: score@30,
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 57 ± 6, OPRL-uncertainty 72 ± 6, Sim-OPRL 80 ± 6", page: paper-halfcheetah.md}
  # ---------------------------------------------------------------- Fig. 2: ablations (Star MDP)
  - {section: Fig. 2, claim: "Star MDP: dropping output pessimism, rollout pessimism or optimism each lowers the return reached",
     kind: ahead, suite: ablations, env: star-mdp, measure: final_score,
     pairs: [[sim-oprl, sim-oprl/no-output-pessimism], [sim-oprl, sim-oprl/no-rollout-pessimism],
             [sim-oprl, sim-oprl/no-optimism]],
     paper: "each ablation below Sim-OPRL (Fig. 2 curves)", page: ablations.md}
  # ---------------------------------------------------------------- Fig. 3: dataset size and optimality
  - {section: Fig. 3a, claim: "Star MDP: the N_p needed falls as the offline dataset grows", kind: trend,
     suite: sweeps, env: star-mdp, measure: np_to_eps, falls: true, strategies: [sim-oprl, oprl-uncertainty],
     datasets: [size-5, size-10, size-20, size-40, size-100, size-200, size-500],
     paper: "falls from size 5 to 500 (Fig. 3a)", page: sweeps.md}
  - {section: Fig. 3b, claim: "Star MDP: the N_p needed is lowest for near-optimal but diverse data (neither end of mix-Q)",
     kind: interior, suite: sweeps, env: star-mdp, measure: np_to_eps, strategies: [sim-oprl, oprl-uncertainty],
     datasets: [mix-1, mix-0.5, mix-0.25, mix-0.1, mix-0.05, mix-0],
     paper: "lowest between fully optimal and fully random data (Fig. 3b)", page: sweeps.md}
