"""Per-trial wall time per environment and strategy of finished run folders.

    python benchmarks/trial_times.py runs/paper-tabular [more run folders]

Reads each folder's ``trials.csv`` (Tune's ``time_total_s`` of every trial)
and ``run.json`` (the run's wall time) and prints a markdown table.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd


def main(folders: list[str]) -> None:
    frames = []
    for folder in map(Path, folders):
        record = json.loads((folder / "run.json").read_text())
        print(f"- `{record['command']}`: {record['trials']} trials, wall time {record['wall_time_s']:.0f} s")
        frames.append(pd.read_csv(folder / "trials.csv").assign(run=folder.name))
    trials = pd.concat(frames, ignore_index=True)
    table = (
        trials[trials["status"] == "finished"]
        .groupby(["run", "env", "strategy"])["time_s"]
        .agg(["count", "mean", "min", "max"])
        .round(1)
        .reset_index()
    )
    print()
    print_markdown(table)


def print_markdown(table: pd.DataFrame) -> None:
    """Print a data frame as a markdown table."""
    print("| " + " | ".join(map(str, table.columns)) + " |")
    print("|" + "---|" * len(table.columns))
    for row in table.itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
