"""Where the time of a suite's run folder, built in pieces, went.

    python benchmarks/suite_time.py results/paper paper

Prints markdown: one row per piece (the folder's ``run.json``: its ``earlier`` records and its
own, with command, commit, wall time and seconds building datasets), then per included suite and
per environment and strategy of the suite's plan (``pbrl_bench.experiment.suite``) the finished
trials and their trial-seconds (each trial's own time: trials run side by side add up to more
than the wall time; an interrupted trial's seconds are in its piece's wall time only).

Each trial counts once: the seconds its ``DONE`` marker in ``finished/`` records. Markers older
than recorded times hold none. An environment and strategy whose trials all lack them is given
the most seconds that any one piece's ``by_strategy`` record gives it, shared equally among its
trials. That is a lower bound: a piece that restored Ray Tune's state of the same plan reports its
finished trials' seconds again, and one with another plan replays them in a fraction of a second,
so only a group that two pieces ran in parts is undercounted. A group with trials of both kinds
is refused.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from pbrl_bench.experiment import suite
from pbrl_bench.run.runner import DONE, FINISHED, pieces_wall_time, trial_time


def pieces(folder: Path) -> list[dict[str, Any]]:
    """The run records of ``folder``, oldest first."""
    record = json.loads((folder / "run.json").read_text())
    return [*record.pop("earlier", []), record]


def groups(folder: Path, suite_name: str) -> dict[str, dict[str, str]]:
    """Per finished trial id of the suite's plan, its ``by_suite`` and ``by_strategy`` keys."""
    keys = {}
    for trial, origin in suite.expand_with_origins(suite.get_suite(suite_name)):
        if (folder / FINISHED / trial.trial_id / DONE).is_file():
            keys[trial.trial_id] = {"by_suite": origin, "by_strategy": f"{trial.env} {trial.strategy}"}
    return keys


def trial_seconds(folder: Path, keys: dict[str, dict[str, str]],
                  records: list[dict[str, Any]]) -> dict[str, float]:
    """Seconds per finished trial id (see the module's note on trials without a recorded time)."""
    seconds = {trial_id: trial_time(folder / FINISHED / trial_id / DONE) for trial_id in keys}
    members: dict[str, list[str]] = defaultdict(list)
    for trial_id, key in keys.items():
        members[key["by_strategy"]].append(trial_id)
    for group, ids in members.items():
        untimed = [trial_id for trial_id in ids if seconds[trial_id] is None]
        if untimed and len(untimed) < len(ids):
            raise SystemExit(f"{group}: {len(untimed)} of its {len(ids)} trials have no recorded seconds")
        if untimed:
            most = max(float(r.get("by_strategy", {}).get(group, {}).get("trial_s", 0)) for r in records)
            seconds.update({trial_id: most / len(ids) for trial_id in ids})
    return {trial_id: float(value or 0) for trial_id, value in seconds.items()}


def main(folder: Path, suite_name: str) -> None:
    records = pieces(folder)
    print("| piece | command | commit | wall time s | datasets s |")
    print("|---|---|---|---|---|")
    for number, record in enumerate(records, 1):
        wall = record.get("wall_time_s")
        print(f"| {number} | `{record['command']}` | `{record['commit'][:7]}` | "
              f"{'interrupted' if wall is None else f'{wall:.0f}'} | {record.get('datasets_s', '')} |")
    total = pieces_wall_time(json.loads((folder / "run.json").read_text()))
    wall = total["wall_time_s"]
    print(f"\n{total['count']} pieces: wall time {wall:.0f} s ({wall / 3600:.2f} h) together, "
          f"plus {total['datasets_s']:.0f} s building datasets where recorded\n")
    keys = groups(folder, suite_name)
    per_trial = trial_seconds(folder, keys, records)
    everything = sum(per_trial.values())
    for name, title in (("by_suite", "included suite"), ("by_strategy", "environment and strategy")):
        rows: dict[str, tuple[int, float]] = {}
        for trial_id, key in keys.items():
            trials, seconds = rows.get(key[name], (0, 0.0))
            rows[key[name]] = (trials + 1, seconds + per_trial[trial_id])
        print(f"| {title} | trials | trial-s | share |")
        print("|---|---|---|---|")
        for key, (trials, seconds) in sorted(rows.items(), key=lambda item: -item[1][1]):
            print(f"| {key} | {trials} | {seconds:.0f} | {seconds / everything:.0%} |")
        print(f"| all | {len(keys)} | {everything:.0f} | 100% |\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2])
