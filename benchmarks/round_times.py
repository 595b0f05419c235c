"""Wall time of one elicitation round, per strategy, and how it grows with N_p, from run folders.

    python benchmarks/round_times.py runs/paper-minigrid [more run folders]

Every checkpoint of a trial is one report to Ray Tune, whose ``result.json``
line records ``time_this_iter_s``: for the first checkpoint (N_p = 0) the
set-up (dataset load, transition fit or cache read, tabulation, first
evaluation), for every later one a round (select, label, reward refit,
checkpoint). Prints, per environment and strategy, the mean set-up time, the
mean round time over the first and the second half of the budget, and the mean
trial time, as a markdown table.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
from trial_times import print_markdown

PARTS = ["set-up", "rounds, first half", "rounds, second half"]


def rounds(folder: Path) -> pd.DataFrame:
    rows = []
    for trial in pd.read_csv(folder / "trials.csv").itertuples():
        if trial.status != "finished" or trial.strategy == "references":
            continue
        lines = (folder / trial.path / "result.json").read_text().splitlines()
        for line in lines:
            result = json.loads(line)
            rows.append({"env": trial.env, "strategy": trial.strategy, "seed": trial.seed,
                         "n_prefs": result["n_prefs"], "seconds": result["time_this_iter_s"],
                         "trial_s": trial.time_s})
    return pd.DataFrame(rows)


def main(folders: list[str]) -> None:
    data = pd.concat([rounds(Path(f)) for f in folders], ignore_index=True)
    budget = data.groupby("env")["n_prefs"].transform("max")
    data["part"] = "set-up"
    data.loc[data["n_prefs"] > 0, "part"] = "rounds, first half"
    data.loc[data["n_prefs"] > budget / 2, "part"] = "rounds, second half"
    table = data.pivot_table(index=["env", "strategy"], columns="part", values="seconds", aggfunc="mean")
    table["trial"] = data.groupby(["env", "strategy"])["trial_s"].mean()
    print_markdown(table.round(1).reset_index()[["env", "strategy", *PARTS, "trial"]])


if __name__ == "__main__":
    main(sys.argv[1:])
