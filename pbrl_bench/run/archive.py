"""A run folder's record, small enough to commit: what the boards and ``--resume`` read back.

``pbrl-bench archive RUN DEST`` copies, from a run folder (``runs/NAME``):

- ``run.json`` (command, commit, wall time), ``plan.json`` (the ids the run started with) and
  ``trials.csv`` (status and time of each trial, read by ``--dry-run`` estimates);
- for each finished trial, ``finished/ID/`` with its ``config.yaml``, ``curve.csv`` and ``DONE``;
- ``curves.csv``, written from the curves of every finished trial the archive holds (earlier
  pieces' too, when a run grew across sessions), only when every planned trial finished.

Query logs (``queries.jsonl``, up to a megabyte per trial) and Ray Tune's own state stay in the
run folder. ``pbrl-bench leaderboard DEST`` reads an archive as it reads a run folder (an archive
without ``curves.csv`` is reported as incomplete), and a copy of it under ``runs/`` resumes:
``--resume`` replays its finished trials and runs the rest.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.run.runner import DONE, EXPERIMENT, FINISHED, PLAN, finished_trials

TRIAL_FILES = ("config.yaml", "curve.csv", DONE)
"""What an archive keeps of a finished trial (``DONE`` last)."""
RUN_FILES = ("run.json", PLAN, "trials.csv")


@dataclass(frozen=True)
class Archived:
    """trials: finished trials now in the archive; planned: trials the run started with (``plan.json``;
    the finished count when it has none); complete: every planned trial finished (``curves.csv`` written)."""

    trials: int
    planned: int

    @property
    def complete(self) -> bool:
        return self.trials >= self.planned


def archive(run: Path, dest: Path) -> Archived:
    """Copy ``run``'s record and finished trials into ``dest`` (created, or brought up to date: trials
    already there are kept). One-line error when ``run`` holds no finished trial."""
    run, dest = Path(run), Path(dest)
    if run.resolve() == dest.resolve():
        raise PbrlBenchError(f"archive: {dest} is the run folder itself; choose another destination")
    done = sorted(finished_trials(run))
    if not done:
        raise PbrlBenchError(f"{run}: no finished trial (is it a pbrl-bench run folder?)")
    for trial in done:
        source = run / FINISHED / trial if (run / FINISHED / trial / DONE).exists() else run / EXPERIMENT / trial
        target = dest / FINISHED / trial
        if (target / DONE).exists():
            continue
        target.mkdir(parents=True, exist_ok=True)
        for name in TRIAL_FILES:
            shutil.copy2(source / name, target / name)
    for name in RUN_FILES:
        if (run / name).exists():
            shutil.copy2(run / name, dest / name)
    kept = sorted(p.parent.name for p in (dest / FINISHED).glob(f"*/{DONE}"))
    planned = json.loads((dest / PLAN).read_text()) if (dest / PLAN).exists() else kept
    result = Archived(trials=len(set(kept) & set(planned)), planned=len(planned))
    curves = dest / "curves.csv"
    if result.complete:
        # every finished trial, not only the plan's: a board reads curves.csv instead of finished/
        frames = [pd.read_csv(dest / FINISHED / t / "curve.csv").assign(trial_id=t) for t in kept]
        frame = pd.concat(frames, ignore_index=True)
        frame.sort_values(["env", "dataset", "strategy", "seed", "n_prefs"], kind="stable").to_csv(
            curves, index=False)
    elif curves.exists():  # an earlier, complete archive of a run that has since grown
        curves.unlink()
    return result
