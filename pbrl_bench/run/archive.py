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

import csv
import dataclasses
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.references import REFERENCE_ROWS
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.defaults import resolve
from pbrl_bench.experiment.readings import as_recorded, describe, overrides_of, parse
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


# ------------------------------------------------ what an archived trial ran under


RECORDED_SETTINGS = ("lambda_T", "lambda_R", "reward_model", "termination", "labeller", "learner")
"""Settings a curve records (its columns) that a config may leave to the environment's default."""


def ran_as(config: TrialConfig, env: Environment, curve: Path) -> TrialConfig:
    """``config`` as its finished trial ran, read off its curve: the readings (non-default part)
    it ran under, those it does not name taking their value from before they were named; and
    each setting the config left to a default whose recorded value differs from today's default,
    named. So a changed default never makes an archived trial pass for a trial of the new one."""
    with curve.open(newline="") as f:
        row = next(csv.DictReader(f), None) or {}
    recorded = parse(row["readings"]) if row.get("readings") else None
    used = readings_used("references" if config.kind == "references" else config.strategy)
    readings = overrides_of({**as_recorded(recorded, env, used), **config.readings}, env)
    now, settings = resolve(config, env), {}
    for name in RECORDED_SETTINGS:
        if getattr(config, name) is None and row.get(name) not in (None, ""):
            value = type(getattr(now, name))(row[name])
            if value != getattr(now, name):
                settings[name] = value
    return dataclasses.replace(config, readings=readings, **settings)


def with_recorded_readings(curves: pd.DataFrame) -> pd.DataFrame:
    """``curves`` with every reading named in its ``readings`` column: a reading a trial's record
    does not name (written before it was named) takes its value from then
    (:func:`pbrl_bench.experiment.readings.as_recorded`). Curves of an environment not installed
    here keep what they record."""
    column = curves["readings"] if "readings" in curves.columns else [None] * len(curves)
    known: dict[tuple[str, str, Any], Any] = {}
    filled = []
    for env, strategy, described in zip(curves["env"], curves["strategy"], column):
        key = (env, strategy, described if isinstance(described, str) else None)
        if key not in known:
            try:
                environment = registry.environment(env)
            except PbrlBenchError:
                known[key] = key[2]
            else:
                known[key] = describe(as_recorded(parse(key[2]) if key[2] is not None else None, environment,
                                                  readings_used(strategy)))
        filled.append(known[key])
    return curves.assign(readings=filled)


def readings_used(strategy: str) -> frozenset[str] | None:
    """The harness readings strategy ``strategy`` (or a reference row, which uses none) can depend
    on: its ``readings_used``; ``None`` (all) for a strategy not installed here."""
    if strategy in REFERENCE_ROWS or strategy == "references":
        return frozenset()
    try:
        return getattr(registry.get("strategy", strategy).factory, "readings_used", None)
    except PbrlBenchError:
        return None
