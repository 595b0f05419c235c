# The paper's claims (Pace et al., ICLR 2025), as the paper makes them: its numbers (mean ± 95% CI
# over 6 experiments, scores normalised to 0-100), where it makes each (`section`), and the
# direction. Never ours: `pbrl-bench leaderboard RUN... --claims leaderboards/paper-claims.yaml
# --out leaderboards/paper` judges them on the run folders' curves (pbrl_bench/report/scoreboard.py
# says how) and writes paper.md, paper.csv and the verdicts block of leaderboards/README.md.
#
# Every N_p claim is judged on both scales: to within ε of 100 (np_to_eps, the paper's) and to
# within ε of the seed's pi-star-offline (np_to_offline). Claims read from curves (Figs. 1-2) are
# judged by the mean score over the budget (auc), then by the final score.
# `no_worse` restates a tie of the paper ("4 ± 2" for both); its tolerance is the sum of the
# paper's two 95% half-widths, the widest difference its intervals leave open.
# Where the paper bolds two methods (Table 3 Medium, every row of Table 4), only their lead over
# the unbolded one is claimed.
epsilon: 20
claims:
  # ---------------------------------------------------------------- Table 2: N_p to ε = 20, Sim-OPRL
  - {section: Table 2, claim: "Star MDP: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 32 ± 4, OPRL-uncertainty 30 ± 4, Sim-OPRL 4 ± 2", page: paper-tabular.md}
  - {section: Table 2, claim: "Gridworld: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 105 ± 11, OPRL-uncertainty 66 ± 7, Sim-OPRL 49 ± 7", page: paper-tabular.md}
  - {section: Table 2, claim: "MiniGrid-FourRooms: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 92 ± 7, OPRL-uncertainty 53 ± 5, Sim-OPRL 41 ± 5", page: paper-minigrid.md}
  - {section: Table 2, claim: "HalfCheetah-Random: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 108 ± 9, OPRL-uncertainty 71 ± 8, Sim-OPRL 50 ± 10", page: paper-halfcheetah.md}
  - {section: Table 2, claim: "Sepsis: Sim-OPRL needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform ✗, OPRL-uncertainty 642 ± 72, Sim-OPRL 225 ± 46", page: paper-sepsis.md}
  # ---------------------------------------------------------------- Table 2: OPRL-uncertainty against OPRL-uniform
  - {section: Table 2, claim: "Star MDP: OPRL-uncertainty needs no more N_p than OPRL-uniform", kind: no_worse,
     tolerance: 8, suite: paper-tabular, env: star-mdp, measure: [np_to_eps, np_to_offline],
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 30 ± 4, OPRL-uniform 32 ± 4", page: paper-tabular.md}
  - {section: Table 2, claim: "Gridworld: OPRL-uncertainty needs fewer N_p than OPRL-uniform", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: [np_to_eps, np_to_offline],
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 66 ± 7, OPRL-uniform 105 ± 11", page: paper-tabular.md}
  - {section: Table 2, claim: "MiniGrid-FourRooms: OPRL-uncertainty needs fewer N_p than OPRL-uniform", kind: ahead,
     suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: [np_to_eps, np_to_offline],
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 53 ± 5, OPRL-uniform 92 ± 7", page: paper-minigrid.md}
  - {section: Table 2, claim: "HalfCheetah-Random: OPRL-uncertainty needs fewer N_p than OPRL-uniform", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: [np_to_eps, np_to_offline],
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 71 ± 8, OPRL-uniform 108 ± 9", page: paper-halfcheetah.md}
  - {section: Table 2, claim: "Sepsis: OPRL-uncertainty needs fewer N_p than OPRL-uniform", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: [np_to_eps, np_to_offline],
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 642 ± 72, OPRL-uniform ✗", page: paper-sepsis.md}
  # ---------------------------------------------------------------- Table 2 (grey column) and §5: PbOP (online)
  - {section: Table 2, claim: "Star MDP: PbOP (online) needs no more N_p than Sim-OPRL", kind: no_worse,
     tolerance: 4, suite: paper-tabular, env: star-mdp, measure: [np_to_eps, np_to_offline],
     pairs: [[pbop, sim-oprl]], paper: "PbOP 4 ± 2, Sim-OPRL 4 ± 2", page: paper-tabular.md}
  - {section: Table 2, claim: "Star MDP: PbOP (online) needs fewer N_p than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: [np_to_eps, np_to_offline],
     pairs: [[pbop, oprl-uniform], [pbop, oprl-uncertainty]],
     paper: "PbOP 4 ± 2, OPRL-uniform 32 ± 4, OPRL-uncertainty 30 ± 4", page: paper-tabular.md}
  - {section: Table 2, claim: "Gridworld: PbOP (online) needs fewer N_p than every offline method", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: [np_to_eps, np_to_offline],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]],
     paper: "PbOP 32 ± 4, Sim-OPRL 49 ± 7, OPRL-uniform 105 ± 11, OPRL-uncertainty 66 ± 7", page: paper-tabular.md}
  - {section: Table 2, claim: "MiniGrid-FourRooms: PbOP (online) needs fewer N_p than every offline method",
     kind: ahead, suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: [np_to_eps, np_to_offline],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]],
     paper: "PbOP 25 ± 3, Sim-OPRL 41 ± 5, OPRL-uniform 92 ± 7, OPRL-uncertainty 53 ± 5", page: paper-minigrid.md}
  - {section: Table 2, claim: "HalfCheetah-Random: PbOP (online) needs fewer N_p than every offline method",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: [np_to_eps, np_to_offline],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]],
     paper: "PbOP 36 ± 3, Sim-OPRL 50 ± 10, OPRL-uniform 108 ± 9, OPRL-uncertainty 71 ± 8",
     page: paper-halfcheetah.md}
  - {section: Table 2, claim: "Sepsis: PbOP (online) needs fewer N_p than every offline method", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: [np_to_eps, np_to_offline],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]],
     paper: "PbOP 75 ± 11, Sim-OPRL 225 ± 46, OPRL-uniform ✗, OPRL-uncertainty 642 ± 72", page: paper-sepsis.md}
  # ---------------------------------------------------------------- Fig. 1 and §5: the return curves
  # "Within the offline approaches, Sim-OPRL consistently achieves better environment returns than OPRL"
  - {section: Fig. 1, claim: "Star MDP: Sim-OPRL reaches higher returns than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: [auc, final_score],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1a curves", page: paper-tabular.md}
  - {section: Fig. 1, claim: "Gridworld: Sim-OPRL reaches higher returns than both OPRL variants", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: [auc, final_score],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1b curves", page: paper-tabular.md}
  - {section: Fig. 1, claim: "MiniGrid-FourRooms: Sim-OPRL reaches higher returns than both OPRL variants",
     kind: ahead, suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: [auc, final_score],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1c curves", page: paper-minigrid.md}
  - {section: Fig. 1, claim: "HalfCheetah-Random: Sim-OPRL reaches higher returns than both OPRL variants",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: [auc, final_score],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1d curves",
     page: paper-halfcheetah.md}
  - {section: Fig. 1, claim: "Sepsis: Sim-OPRL reaches higher returns than both OPRL variants", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: [auc, final_score],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]], paper: "Fig. 1e curves", page: paper-sepsis.md}
  # "the importance of optimism with respect to the reward uncertainty, both in OPRL in Fig. 1 ..."
  - {section: Fig. 1, claim: "Star MDP: OPRL-uncertainty reaches higher returns than OPRL-uniform", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: [auc, final_score], pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "Fig. 1a curves (§5, Algorithm Ablations)", page: paper-tabular.md}
  - {section: Fig. 1, claim: "Gridworld: OPRL-uncertainty reaches higher returns than OPRL-uniform", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: [auc, final_score], pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "Fig. 1b curves (§5, Algorithm Ablations)", page: paper-tabular.md}
  - {section: Fig. 1, claim: "MiniGrid-FourRooms: OPRL-uncertainty reaches higher returns than OPRL-uniform",
     kind: ahead, suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: [auc, final_score],
     pairs: [[oprl-uncertainty, oprl-uniform]], paper: "Fig. 1c curves (§5, Algorithm Ablations)",
     page: paper-minigrid.md}
  - {section: Fig. 1, claim: "HalfCheetah-Random: OPRL-uncertainty reaches higher returns than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: [auc, final_score],
     pairs: [[oprl-uncertainty, oprl-uniform]], paper: "Fig. 1d curves (§5, Algorithm Ablations)",
     page: paper-halfcheetah.md}
  - {section: Fig. 1, claim: "Sepsis: OPRL-uncertainty reaches higher returns than OPRL-uniform", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: [auc, final_score], pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "Fig. 1e curves (§5, Algorithm Ablations)", page: paper-sepsis.md}
  # "the PbOP method naturally reaches a superior policy with fewer samples"
  - {section: Fig. 1, claim: "Star MDP: PbOP (online) reaches a better policy than every offline method", kind: ahead,
     suite: paper-tabular, env: star-mdp, measure: [auc, final_score],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]], paper: "Fig. 1a curves",
     page: paper-tabular.md}
  - {section: Fig. 1, claim: "Gridworld: PbOP (online) reaches a better policy than every offline method", kind: ahead,
     suite: paper-tabular, env: gridworld, measure: [auc, final_score],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]], paper: "Fig. 1b curves",
     page: paper-tabular.md}
  - {section: Fig. 1, claim: "MiniGrid-FourRooms: PbOP (online) reaches a better policy than every offline method",
     kind: ahead, suite: paper-minigrid, env: minigrid-fourrooms, dataset: d4rl, measure: [auc, final_score],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]], paper: "Fig. 1c curves",
     page: paper-minigrid.md}
  - {section: Fig. 1, claim: "HalfCheetah-Random: PbOP (online) reaches a better policy than every offline method",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: [auc, final_score],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]], paper: "Fig. 1d curves",
     page: paper-halfcheetah.md}
  - {section: Fig. 1, claim: "Sepsis: PbOP (online) reaches a better policy than every offline method", kind: ahead,
     suite: paper-sepsis, env: sepsis, measure: [auc, final_score],
     pairs: [[pbop, sim-oprl], [pbop, oprl-uniform], [pbop, oprl-uncertainty]], paper: "Fig. 1e curves",
     page: paper-sepsis.md}
  # ---------------------------------------------------------------- Table 3: N_p on HalfCheetah datasets (Random is Table 2's row)
  - {section: Table 3, claim: "HalfCheetah-Medium: Sim-OPRL needs fewer N_p than OPRL-uniform", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform]],
     paper: "Sim-OPRL 36 ± 8 and OPRL-uncertainty 49 ± 6 (both bold), OPRL-uniform 63 ± 8", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah-Medium: OPRL-uncertainty needs fewer N_p than OPRL-uniform", kind: ahead,
     suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: [np_to_eps, np_to_offline],
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 49 ± 6 (bold), OPRL-uniform 63 ± 8", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah-Medium-Expert: Sim-OPRL needs fewer N_p than both OPRL variants",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert, measure: [np_to_eps, np_to_offline],
     pairs: [[sim-oprl, oprl-uniform], [sim-oprl, oprl-uncertainty]],
     paper: "OPRL-uniform 47 ± 8, OPRL-uncertainty 45 ± 6, Sim-OPRL 30 ± 8 (bold)", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah-Medium-Expert: OPRL-uncertainty needs no more N_p than OPRL-uniform",
     kind: no_worse, tolerance: 14, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert,
     measure: [np_to_eps, np_to_offline], pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 45 ± 6, OPRL-uniform 47 ± 8", page: paper-halfcheetah.md}
  - {section: Table 3, claim: "HalfCheetah: the N_p needed falls from Random to Medium to Medium-Expert", kind: trend,
     suite: paper-halfcheetah, env: halfcheetah, measure: [np_to_eps, np_to_offline], falls: true,
     strategies: [sim-oprl, oprl-uncertainty, oprl-uniform], datasets: [random, medium, medium-expert],
     paper: "Sim-OPRL 50 → 36 → 30, OPRL-uncertainty 71 → 49 → 45, OPRL-uniform 108 → 63 → 47 (App. C: fewer preferences as the dataset becomes more optimal)",
     page: paper-halfcheetah.md}
  # ---------------------------------------------------------------- Table 4: the score at N_p = 30
  - {section: Table 4, claim: "HalfCheetah-Random at N_p = 30: Sim-OPRL scores higher than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: score@30,
     pairs: [[sim-oprl, oprl-uniform]],
     paper: "Sim-OPRL 49 ± 9 and OPRL-uncertainty 47 ± 10 (both bold), OPRL-uniform 17 ± 7", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Medium at N_p = 30: Sim-OPRL scores higher than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: score@30,
     pairs: [[sim-oprl, oprl-uniform]],
     paper: "Sim-OPRL 69 ± 7 and OPRL-uncertainty 63 ± 6 (both bold), OPRL-uniform 43 ± 6", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Medium-Expert at N_p = 30: Sim-OPRL scores higher than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert, measure: score@30,
     pairs: [[sim-oprl, oprl-uniform]],
     paper: "Sim-OPRL 80 ± 6 and OPRL-uncertainty 72 ± 6 (both bold), OPRL-uniform 57 ± 6", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Random at N_p = 30: OPRL-uncertainty scores higher than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: random, measure: score@30,
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 47 ± 10 (bold), OPRL-uniform 17 ± 7", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Medium at N_p = 30: OPRL-uncertainty scores higher than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium, measure: score@30,
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 63 ± 6 (bold), OPRL-uniform 43 ± 6", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah-Medium-Expert at N_p = 30: OPRL-uncertainty scores higher than OPRL-uniform",
     kind: ahead, suite: paper-halfcheetah, env: halfcheetah, dataset: medium-expert, measure: score@30,
     pairs: [[oprl-uncertainty, oprl-uniform]],
     paper: "OPRL-uncertainty 72 ± 6 (bold), OPRL-uniform 57 ± 6", page: paper-halfcheetah.md}
  - {section: Table 4, claim: "HalfCheetah: the score at N_p = 30 rises from Random to Medium to Medium-Expert",
     kind: trend, suite: paper-halfcheetah, env: halfcheetah, measure: score@30, falls: false,
     strategies: [sim-oprl, oprl-uncertainty, oprl-uniform], datasets: [random, medium, medium-expert],
     paper: "Sim-OPRL 49 → 69 → 80, OPRL-uncertainty 47 → 63 → 72, OPRL-uniform 17 → 43 → 57 (App. C: suboptimal datasets achieve lower returns)",
     page: paper-halfcheetah.md}
  # ---------------------------------------------------------------- Fig. 2: ablations (Star MDP)
  - {section: Fig. 2, claim: "Star MDP: dropping output pessimism, rollout pessimism or optimism each lowers the return reached",
     kind: ahead, suite: ablations, env: star-mdp, measure: [auc, final_score],
     pairs: [[sim-oprl, sim-oprl/no-output-pessimism], [sim-oprl, sim-oprl/no-rollout-pessimism],
             [sim-oprl, sim-oprl/no-optimism]],
     paper: "each ablation below Sim-OPRL (Fig. 2 curves)", page: ablations.md}
  # ---------------------------------------------------------------- Fig. 3: dataset size and optimality (Star MDP)
  - {section: Fig. 3a, claim: "Star MDP: the N_p needed falls as the offline dataset grows", kind: trend,
     suite: sweeps, env: star-mdp, measure: [np_to_eps, np_to_offline], falls: true,
     strategies: [sim-oprl, oprl-uncertainty], datasets: [size-5, size-10, size-20, size-40, size-100, size-200, size-500],
     paper: "falls from size 5 to 500, for both strategies (Fig. 3a)", page: sweeps.md}
  # mix-1 (fully optimal, density ratio 1) is left out: the paper names it the exception to the trend
  - {section: Fig. 3b, claim: "Star MDP: the N_p needed grows with the density ratio of the data to π*", kind: trend,
     suite: sweeps, env: star-mdp, measure: [np_to_eps, np_to_offline], falls: false,
     strategies: [sim-oprl, oprl-uncertainty], datasets: [mix-0.5, mix-0.25, mix-0.1, mix-0.05, mix-0],
     paper: "more preferences as the data covers π* less (Fig. 3b; a fully optimal, non-diverse dataset is the stated exception)",
     page: sweeps.md}
  # ---------------------------------------------------------------- Fig. 6a: model accuracy and dataset size (Star MDP)
  - {section: Fig. 6a, claim: "Star MDP: transition and preference model accuracy rise with the offline dataset's size",
     kind: trend, suite: sweeps, env: star-mdp, measure: [transition_accuracy@10, preference_accuracy@10],
     falls: false, strategies: [sim-oprl, oprl-uncertainty],
     datasets: [size-5, size-10, size-20, size-40, size-100, size-200, size-500],
     paper: "a steady improvement in both models as the data grows (Fig. 6a, App. C; after 10 preferences, 20 experiments)",
     page: sweeps.md}
  # ---------------------------------------------------------------- Fig. 6b: model accuracy and dataset optimality (Star MDP)
  # mix-1 (fully optimal) is one of the two ends here: the paper names both extremes
  - {section: Fig. 6b, claim: "Star MDP: both models are least accurate at both ends of the optimality sweep",
     kind: interior, suite: sweeps, env: star-mdp, measure: [transition_accuracy@10, preference_accuracy@10],
     strategies: [sim-oprl, oprl-uncertainty], datasets: [mix-1, mix-0.5, mix-0.25, mix-0.1, mix-0.05, mix-0],
     paper: "low accuracy at both extremes, the highest at intermediate density ratios (Fig. 6b, App. C)",
     page: sweeps.md}
