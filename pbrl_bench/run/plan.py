"""The plan of a run (``run --dry-run``): its trials per environment and strategy, and an estimated
wall time for a number of workers, from the per-trial times of earlier runs.

A trial's time is estimated from the finished trials of earlier run folders (their ``trials.csv``,
each trial's ``config.yaml``, and the ``DONE`` markers of kept trials ``trials.csv`` does not
list, as in an archive of several pieces), else from the committed figures in ``trial_times.csv``
(written by ``benchmarks/trial_times.py --figures``). The first match wins:
(env, dataset, strategy, learner), then (env, strategy, learner); a record that names no learner
ran its environment's default (so figures of one learner never stand for another's trials, whose
cost is mostly the learner's). An elicitation trial's time is scaled by
its budget over the median budget of the matched trials (rounds cost about the same), and a
references trial's time is not scaled. The wall time is the time at which the last trial ends
when the trials start in the run's order, each on the first free worker (Tune's order on a
local Ray with one CPU per trial), each trial holding its worker for its own time plus the
run's *overhead per trial*: what a worker spends outside a trial's own clock (Ray's scheduling,
a worker's start, the run's start and end spread over its trials). A finished run records the
overhead that makes this model give its measured wall time (``run.json``'s ``overhead_s``,
:func:`fit_overhead`); the plan takes the median of the folders' records, else the committed
figure (``trial_times.csv``'s ``# overhead_s:`` line).
"""

from __future__ import annotations

import functools
import heapq
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from pbrl_bench.api import registry
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.defaults import setting

FIGURES = Path(__file__).with_name("trial_times.csv")
"""Committed per-trial times: env, dataset, strategy, learner (optional: absent or empty, the
environment's default), budget (median), time_s (mean), trials, run; and a comment line
``# overhead_s: X``, the median overhead per trial of the runs it was made from."""
OVERHEAD = "# overhead_s:"
KEYS = (("env", "dataset", "strategy", "learner"), ("env", "strategy", "learner"))
COLUMNS = ["env", "dataset", "strategy", "learner", "budget", "time_s"]


@functools.cache
def learner_of(env: str, learner: str | None) -> str:
    """The learner a trial on ``env`` runs: ``learner`` when named, else the environment's default
    (``?`` for an environment not installed here, which matches no trial)."""
    if isinstance(learner, str) and learner:
        return learner
    try:
        return str(setting("learner", None, registry.environment(env)))
    except PbrlBenchError:
        return "?"


def recorded_times(folders: list[Path]) -> pd.DataFrame:
    """Finished trials of ``folders``: one row per trial (env, dataset, strategy, budget, time_s),
    from each folder's ``trials.csv`` and, for the kept trials it does not list (those of an
    archive's earlier pieces), from their ``DONE`` markers where these record the seconds."""
    from pbrl_bench.run.runner import DONE, FINISHED, trial_time

    def budget(config: dict) -> float:
        return float(config["budget"]) if config.get("budget") else np.nan

    rows = []
    for folder in map(Path, folders):
        table = folder / "trials.csv"
        trials = pd.read_csv(table) if table.is_file() else pd.DataFrame(columns=["trial_id", "status", "time_s"])
        for trial in trials[(trials["status"] == "finished") & trials["time_s"].notna()].itertuples():
            config = folder / FINISHED / str(trial.trial_id) / "config.yaml"
            recorded = yaml.safe_load(config.read_text()) if config.is_file() else {}
            rows.append({"env": trial.env, "dataset": str(trial.dataset), "strategy": trial.strategy,
                         "learner": learner_of(trial.env, recorded.get("learner")),
                         "budget": budget(recorded) if recorded else np.nan, "time_s": float(trial.time_s)})
        listed = set(trials["trial_id"].astype(str))
        for done in sorted((folder / FINISHED).glob(f"*/{DONE}")):
            config_path = done.with_name("config.yaml")
            seconds = trial_time(done)
            if done.parent.name in listed or seconds is None or not config_path.is_file():
                continue
            config = yaml.safe_load(config_path.read_text())
            rows.append({"env": config["env"], "dataset": str(config["dataset"]), "strategy": config["strategy"],
                         "learner": learner_of(config["env"], config.get("learner")),
                         "budget": budget(config), "time_s": seconds})
    return pd.DataFrame(rows, columns=COLUMNS)


def read_figures(path: Path) -> pd.DataFrame:
    """A figures file's rows (:data:`FIGURES`'s columns), each with its learner resolved."""
    figures = pd.read_csv(path, comment="#", dtype={"dataset": str, "learner": str})
    named = figures["learner"] if "learner" in figures.columns else pd.Series(None, index=figures.index)
    figures["learner"] = [learner_of(env, None if pd.isna(name) else name)
                          for env, name in zip(figures["env"], named)]
    return figures


def committed_figures() -> pd.DataFrame:
    """The committed figures, as rows of (env, dataset, strategy, learner, budget, time_s)."""
    return read_figures(FIGURES)[COLUMNS]


def committed_overhead() -> float:
    """The committed overhead per trial in seconds (0 where ``trial_times.csv`` names none)."""
    for line in FIGURES.read_text().splitlines():
        if line.startswith(OVERHEAD):
            return float(line[len(OVERHEAD):])
    return 0.0


def recorded_overheads(folders: list[Path]) -> list[float]:
    """The overheads per trial the folders' runs recorded (``run.json`` and its earlier pieces)."""
    found = []
    for folder in map(Path, folders):
        try:
            record = json.loads((folder / "run.json").read_text())
        except (OSError, ValueError):
            continue
        for piece in [*record.get("earlier", []), record]:
            if isinstance(piece.get("overhead_s"), (int, float)):
                found.append(float(piece["overhead_s"]))
    return found


def fit_overhead(seconds: list[float], workers: int, wall_time_s: float) -> float | None:
    """The overhead per trial ``o`` (s) for which :func:`makespan` of ``seconds`` + ``o`` on
    ``workers`` equals the measured ``wall_time_s`` (0 where the trials alone take longer;
    None without trials). The makespan grows with ``o``, so bisection finds it to 0.01 s."""
    if not seconds:
        return None
    low, high = 0.0, wall_time_s
    if makespan(seconds, workers) >= wall_time_s:
        return 0.0
    while high - low > 0.01:
        middle = (low + high) / 2
        low, high = (middle, high) if makespan([s + middle for s in seconds], workers) < wall_time_s \
            else (low, middle)
    return round((low + high) / 2, 2)


def _estimate(trial: TrialConfig, times: pd.DataFrame) -> float:
    """Seconds ``trial`` is expected to take by ``times`` (NaN when nothing matches)."""
    wanted = {"env": trial.env, "dataset": trial.dataset, "strategy": trial.strategy,
              "learner": learner_of(trial.env, trial.learner)}
    for keys in KEYS:
        match = times
        for key in keys:
            match = match[match[key] == wanted[key]]
        if len(match):
            seconds = float(match["time_s"].mean())
            budget = float(match["budget"].median())
            if trial.kind == "elicitation" and budget > 0:
                seconds *= trial.budget / budget
            return seconds
    return float("nan")


@dataclass(frozen=True)
class Plan:
    """trials: one row per trial (env, dataset, strategy, seconds, source); wall_time_s: the
    estimated wall time of the known trials on ``workers``, each with ``overhead_s`` added."""

    trials: pd.DataFrame
    workers: int
    wall_time_s: float
    overhead_s: float = 0.0


def plan(trials: list[TrialConfig], workers: int, folders: list[Path]) -> Plan:
    """Estimate each trial from ``folders``' records, else the committed figures, and the overhead
    per trial likewise."""
    sources = (("earlier runs", recorded_times(folders)), ("committed figures", committed_figures()))
    rows = []
    for trial in trials:
        seconds, source = float("nan"), "unknown"
        for name, times in sources:
            seconds = _estimate(trial, times)
            if np.isfinite(seconds):
                source = name
                break
        rows.append({"env": trial.env, "dataset": trial.dataset, "strategy": trial.strategy,
                     "seconds": seconds, "source": source})
    frame = pd.DataFrame(rows, columns=["env", "dataset", "strategy", "seconds", "source"])
    overheads = recorded_overheads(folders)
    overhead = float(np.median(overheads)) if overheads else committed_overhead()
    known = [seconds + overhead for seconds in frame["seconds"].dropna()]
    return Plan(frame, workers, makespan(known, workers), overhead)


def makespan(seconds: list[float], workers: int) -> float:
    """When the last of ``seconds`` (in start order) ends, each started on the first free worker."""
    free = [0.0] * workers
    end = 0.0
    for duration in seconds:
        start = heapq.heappop(free)
        end = max(end, start + duration)
        heapq.heappush(free, start + duration)
    return end


def describe(result: Plan) -> str:
    """The plan as a markdown table and a closing line with the estimate."""
    frame = result.trials
    table = (frame.groupby(["env", "strategy"], sort=False)
             .agg(trials=("seconds", "size"), mean_s=("seconds", "mean"), total_s=("seconds", "sum"))
             .reset_index())
    lines = ["| env | strategy | trials | estimated s per trial | trial-seconds |", "|---|---|---|---|---|"]
    for row in table.itertuples(index=False):
        each = "?" if np.isnan(row.mean_s) else f"{row.mean_s:.0f}"
        lines.append(f"| {row.env} | {row.strategy} | {row.trials} | {each} | {row.total_s:.0f} |")
    counts = frame["source"].value_counts()
    named = {"earlier runs": "from earlier runs", "committed figures": "from committed figures",
             "unknown": "of unknown time"}
    sources = ", ".join(f"{counts[name]} {text}" for name, text in named.items() if name in counts)
    lines += ["", f"{len(frame)} trials ({sources}); estimated wall time with {result.workers} "
              f"worker{'s' if result.workers != 1 else ''}: {result.wall_time_s / 3600:.2f} h "
              f"({result.wall_time_s:.0f} s, with {result.overhead_s:.1f} s of overhead per trial)"
              + (", not counting the trials of unknown time" if "unknown" in counts else "")]
    return "\n".join(lines)
