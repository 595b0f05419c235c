"""Per-trial wall time per environment and strategy of finished run folders.

    python benchmarks/trial_times.py runs/paper-tabular [more run folders]
    python benchmarks/trial_times.py --figures runs/A runs/B > pbrl_bench/run/trial_times.csv

Reads each folder's ``trials.csv`` (Tune's ``time_total_s`` of every trial)
and ``run.json`` (the run's wall time) and prints a markdown table. With
``--figures`` it prints instead the committed figures ``run --dry-run`` falls
back on: per (env, dataset, strategy), the median budget and mean time of the
finished trials (the later folder wins where two hold the same key).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from pbrl_bench.run.plan import recorded_times


def main(folders: list[str]) -> None:
    frames = []
    for folder in map(Path, folders):
        record = json.loads((folder / "run.json").read_text())
        wall = record.get("wall_time_s")
        ended = "interrupted" if wall is None else f"wall time {wall:.0f} s"
        print(f"- `{record['command']}`: {record['trials']} trials, {ended}")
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


def figures(folders: list[str]) -> None:
    keys = ["env", "dataset", "strategy"]
    frames = [recorded_times([Path(folder)]).assign(run=Path(folder).name) for folder in folders]
    table = (pd.concat(frames, ignore_index=True).groupby(keys + ["run"], sort=False)
             .agg(budget=("budget", "median"), time_s=("time_s", "mean"), trials=("time_s", "size"))
             .reset_index().drop_duplicates(keys, keep="last").round(1))
    print(f"# python benchmarks/trial_times.py --figures {' '.join(folders)}")
    print("# per-trial times on the 2-core machine, the runs' workers sharing its cores")
    print(table[keys + ["budget", "time_s", "trials", "run"]].to_csv(index=False), end="")


def print_markdown(table: pd.DataFrame) -> None:
    """Print a data frame as a markdown table."""
    print("| " + " | ".join(map(str, table.columns)) + " |")
    print("|" + "---|" * len(table.columns))
    for row in table.itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--figures"]:
        figures(sys.argv[2:])
    else:
        main(sys.argv[1:])
