"""Per-trial wall time per environment and strategy of finished run folders.

    python benchmarks/trial_times.py runs/paper-tabular [more run folders]
    python benchmarks/trial_times.py --figures runs/A runs/B > pbrl_bench/run/trial_times.csv
    python benchmarks/trial_times.py --figures --onto pbrl_bench/run/trial_times.csv runs/C > new.csv

Reads each folder's ``trials.csv`` (Tune's ``time_total_s`` of every trial)
and ``run.json`` (the run's wall time) and prints a markdown table. With
``--figures`` it prints instead the committed figures ``run --dry-run`` falls
back on: per (env, dataset, strategy), the median budget and mean time of the
finished trials (the later folder wins where two hold the same key; the learner is part of the
key, a record naming none counted as its environment's default), and a line
``# overhead_s: X``, the median overhead per trial the folders' ``run.json`` records (kept from
``--onto``'s file where they record none). ``--onto FILE`` starts
from the figures of an earlier ``--figures`` output, so folders that are gone keep their rows
and the new folders win where they hold the same key; its command lines are kept.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from pbrl_bench.run.plan import OVERHEAD, read_figures, recorded_overheads, recorded_times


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


def figures(folders: list[str], onto: Path | None = None) -> None:
    keys = ["env", "dataset", "strategy", "learner"]
    frames = [recorded_times([Path(folder)]).assign(run=Path(folder).name) for folder in folders]
    table = (pd.concat(frames, ignore_index=True).groupby(keys + ["run"], sort=False)
             .agg(budget=("budget", "median"), time_s=("time_s", "mean"), trials=("time_s", "size"))
             .reset_index().round(1))
    commands: list[str] = []
    overhead: list[str] = []
    if onto is not None:
        lines = onto.read_text().splitlines()
        commands = [line for line in lines if line.startswith("# python ")]
        overhead = [line for line in lines if line.startswith(OVERHEAD)]
        earlier = read_figures(onto)
        table = pd.concat([earlier, table], ignore_index=True)
    table = table.drop_duplicates(keys, keep="last")
    command = f"# python benchmarks/trial_times.py --figures {' '.join(folders)}"
    for line in dict.fromkeys([*commands, command]):  # in order, once each
        print(line)
    overheads = recorded_overheads([Path(folder) for folder in folders])
    if overheads:
        overhead = [f"{OVERHEAD} {float(np.median(overheads)):.2f}"]
    for line in overhead:
        print(line)
    print("# per-trial times on the 2-core machine, the runs' workers sharing its cores")
    print(table[keys + ["budget", "time_s", "trials", "run"]].to_csv(index=False), end="")


def print_markdown(table: pd.DataFrame) -> None:
    """Print a data frame as a markdown table."""
    print("| " + " | ".join(map(str, table.columns)) + " |")
    print("|" + "---|" * len(table.columns))
    for row in table.itertuples(index=False):
        print("| " + " | ".join(str(v) for v in row) + " |")


if __name__ == "__main__":
    if sys.argv[1:3] == ["--figures", "--onto"]:
        figures(sys.argv[4:], Path(sys.argv[3]))
    elif sys.argv[1:2] == ["--figures"]:
        figures(sys.argv[2:])
    else:
        main(sys.argv[1:])
