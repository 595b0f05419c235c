"""Runs a list of trials as Ray Tune trials and collects their curves."""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import ray
from ray import tune
from ray.tune.logger import TBXLoggerCallback
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
)

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import dataset_cached
from pbrl_bench.models.allocator import ENVIRONMENT, keep_freed_memory
from pbrl_bench.run.dataset_builder import Key, build_dataset, dataset_env
from pbrl_bench.sealed import forkserver
from pbrl_bench.sealed.session import SealedWorkerDied
from pbrl_bench.trial.loop import CURVE_COLUMNS

log = logging.getLogger(__name__)
EXPERIMENT = "tune"
DONE = "DONE"
"""Marker a trial writes after its outputs; a restored trial that has it only replays them."""
FINISHED = "finished"
"""A copy of every finished trial's outputs, outside Tune's folders (Tune may reset the folder of
a trial it did not see finish before the driver was killed)."""
OUTPUTS = ("config.yaml", "curve.csv", "queries.jsonl", DONE)
FAILED = "FAILED"
"""Traceback a trial writes when it raises; a retry (Ray Tune retries every failure) raises it again
instead of rerunning, so only trials whose worker died are run again. ``--resume`` clears it."""
RETRIES = 2
"""Default times Ray Tune restarts a trial whose worker died (SIGKILL, out of memory, a lost node)."""
PLAN = "plan.json"
"""The ids of the trials a run was started with; ``--resume`` restores Tune's own state only
for the same set (Tune would run its saved trials, not new ones)."""
LOCK = "run.lock"
"""Held (``flock``) by the run writing a folder; it holds the run's pid. The kernel drops the lock
when that process dies, however it dies, so a killed run's lock is taken over by the next."""


@contextlib.contextmanager
def lock_output(output: Path):
    """Hold ``output``'s lock while the block runs; a one-line error naming the holder's pid when
    another run holds it."""
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    with open(output / LOCK, "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            raise PbrlBenchError(
                f"{output} is in use by another pbrl-bench run (pid {holder}); wait for it to end "
                "or choose another --output"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        try:
            yield
        finally:
            handle.seek(0)
            handle.truncate()
            fcntl.flock(handle, fcntl.LOCK_UN)


class TrialError(RuntimeError):
    """A trial's earlier attempt raised this (its last traceback line)."""


@dataclass(frozen=True)
class RunSummary:
    """What a run produced: the curves of finished trials and the status of every trial."""

    curves: pd.DataFrame
    trials: pd.DataFrame
    wall_time_s: float


def _trainable(param: dict) -> None:
    """Ray Tune function trainable: one trial; each checkpoint row is a Tune result."""
    from pbrl_bench.trial.loop import run_trial

    trial = param["trial"]

    def report(row: dict) -> None:
        metrics = {k: v for k, v in row.items() if isinstance(v, (int, float))}
        if trial.get("log") == "tensorboard":  # the scalars _ByPreferences logs, and their N_p
            metrics = {k: metrics[k] for k in ("n_prefs", *LOGGED) if k in metrics}
        tune.report(metrics)

    # the trial's folder in the run (Tune's storage path), not Tune's working directory, which a
    # worker reused for another trial keeps from its first trial
    kept = Path(trial["store"]) / trial["id"]
    trial_dir = kept.parent.parent / EXPERIMENT / trial["id"]
    done = trial_dir / DONE
    if not done.exists() and (kept / DONE).exists():  # finished before, folder reset by Tune
        trial_dir.mkdir(parents=True, exist_ok=True)
        for name in OUTPUTS:
            if (kept / name).exists():
                shutil.copy2(kept / name, trial_dir / name)
    if done.exists():
        _keep(trial_dir, kept)  # an earlier attempt may have finished but not kept its outputs
        for row in pd.read_csv(trial_dir / "curve.csv").to_dict("records"):
            report(row)
        return
    failed = trial_dir / FAILED
    if failed.exists():  # an earlier attempt raised: the trial is deterministic, raise it again
        raise TrialError(failed.read_text().strip().splitlines()[-1])
    start = time.perf_counter()
    try:
        run_trial(trial["config"], trial_dir=trial_dir, report=report, sealed=trial.get("sealed", True),
                  run_folder=Path(trial["store"]).parent)
    except Exception as exc:
        # a full disk or a lost mount may be gone on the retry, and a killed sealed worker is
        # rerun like a killed trial process
        if not isinstance(exc, (OSError, SealedWorkerDied)):
            trial_dir.mkdir(parents=True, exist_ok=True)
            failed.write_text(traceback.format_exc())
        raise
    done.write_text(json.dumps({"time_s": round(time.perf_counter() - start, 1)}) + "\n")
    _keep(trial_dir, kept)


def trial_time(done: Path) -> float | None:
    """Seconds a finished trial took when it ran, as its ``DONE`` marker records them (None where
    the marker records none: one written before markers held the time). A replayed trial keeps the
    time of the run that computed it."""
    try:
        return float(json.loads(done.read_text())["time_s"])
    except (OSError, ValueError, TypeError, KeyError):
        return None


def _keep(trial_dir: Path, kept: Path) -> None:
    """Copy a finished trial's outputs to ``kept`` (``DONE`` last), unless they are there already."""
    if (kept / DONE).exists():
        return
    kept.mkdir(parents=True, exist_ok=True)
    for name in OUTPUTS:
        if (trial_dir / name).exists():
            shutil.copy2(trial_dir / name, kept / name)


LOGGED = ("score", "value", "stderr", "u_P")
"""Per-checkpoint scalars ``run --log tensorboard`` writes, against ``N_p``: the score (0–100), the
policy's value and its standard error, the mean ``u_P`` of the pairs asked since the previous
checkpoint (where the strategy gives that reason)."""
class _ByPreferences(TBXLoggerCallback):
    """Ray Tune's TensorBoard logger with ``N_p`` as the step (Tune's own is the report's index, or
    ``timesteps_total`` when it is not 0)."""

    def log_trial_result(self, iteration: int, trial, result: dict) -> None:
        scalars = {k: v for k, v in result.items() if k != "n_prefs"}
        super().log_trial_result(iteration, trial, {**scalars, "timesteps_total": None,
                                                    "training_iteration": int(result["n_prefs"])})


def _trial_dirname(trial) -> str:
    return trial.config["trial"]["id"]


def prepare_datasets(trials: list[TrialConfig], output: Path | None = None, workers: int | None = 1) -> float:
    """Build every missing dataset before trials start in parallel, and return the seconds it
    took. Trials already finished in ``output`` replay from their kept outputs and need no data, so
    their datasets are not built. One missing dataset, or ``workers`` 1, is built in the driver;
    with ``workers`` > 1 (``None``: one per core) several are built in that many child processes
    at once (:mod:`pbrl_bench.run.dataset_builder`; each build is one core's work: a HalfCheetah
    dataset takes minutes); a build's bad input is raised here, one line.
    """
    start = time.perf_counter()
    done = finished_trials(output) if output is not None else set()
    needed = sorted({(t.env, t.dataset, t.seed, json.dumps(t.readings, sort_keys=True)) for t in trials
                     if t.trial_id not in done})
    missing = [key for key in needed if not dataset_cached(dataset_env(key), key[1], key[2])]
    processes = min(workers or os.cpu_count() or 1, len(missing))
    if processes <= 1:
        for key in missing:
            build_dataset(key)
    else:
        _build_in_processes(missing, processes)
    return time.perf_counter() - start


def _build_in_processes(missing: list[Key], processes: int) -> None:
    """Build ``missing`` datasets in ``processes`` child interpreters, every ``processes``-th key
    in each; raise the first one's error line."""
    log.info("building %d datasets in %d processes", len(missing), processes)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))  # the driver's plugins
    with contextlib.ExitStack() as stack:
        logs = [stack.enter_context(tempfile.TemporaryFile("w+")) for _ in range(processes)]
        children = [subprocess.Popen([sys.executable, "-m", "pbrl_bench.run.dataset_builder",
                                      json.dumps(missing[i::processes])],
                                     env=env, stdout=subprocess.DEVNULL, stderr=logs[i])
                    for i in range(processes)]
        codes = [child.wait() for child in children]
        for code, err in zip(codes, logs):
            if code:
                err.seek(0)
                lines = [line.strip() for line in err if line.strip()]
                last = lines[-1] if lines else f"exit status {code}"
                raise PbrlBenchError(last.removeprefix("pbrl-bench: error: "))


def run_trials(
    trials: list[TrialConfig],
    output: Path,
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    resume: bool = False,
    retries: int = RETRIES,
    sealed: bool = True,
    log_format: str | None = None,
) -> RunSummary:
    """Run ``trials`` with Ray Tune into ``output`` and write ``curves.csv`` and ``trials.csv``.

    address: an existing Ray cluster (else ``RAY_ADDRESS``, else a local Ray with
    ``workers`` CPUs, default all). A trial that raises is recorded as failed; the
    others run to the end. ``resume`` restores the Tune experiment in ``output``
    (after a kill) and runs only the trials without finished outputs, failed ones included.
    When the trials differ from those the folder's run started with (``plan.json``; e.g. more
    seeds), Tune's state is not restored: the experiment starts again, and the trials kept in
    ``finished/`` replay instead of rerunning.
    retries: how often Ray Tune restarts a trial whose worker died; the restarted trial runs
    from the start with the same seeds, so its curve is the one an uninterrupted run gives.
    sealed: run each strategy in a sealed worker (docs/architecture.md, "Sealed mode"), forked by
    one server this process starts for the run's trials on this machine.
    log_format: ``"tensorboard"``: Ray Tune's TBX logger writes each trial's :data:`LOGGED` scalars against
    ``N_p`` to ``output/tune/TRIAL/events.out.tfevents.*`` (``tensorboard --logdir output/tune``).
    """
    start = time.perf_counter()
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")  # the legacy reporter honours verbose=0
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    output = Path(output).resolve()
    output.mkdir(parents=True, exist_ok=True)
    prepare_datasets(trials, output, workers)
    keep_freed_memory()  # before the sealed-worker server and Ray's workers start: they inherit it
    if sealed:
        os.environ[forkserver.SERVER_VARIABLE] = forkserver.address()
    address = address or os.environ.get("RAY_ADDRESS")
    if not ray.is_initialized():
        ray.init(
            address=address,
            num_cpus=None if address else (workers or os.cpu_count()),
            include_dashboard=False,
            log_to_driver=False,
            logging_level=logging.ERROR,
            runtime_env={"env_vars": _forwarded_env()},
        )
    by_id = {t.trial_id: t for t in trials}
    store = str(output / FINISHED)
    space = {"trial": tune.grid_search([{"id": i, "config": t.to_dict(), "store": store, "sealed": sealed,
                                         **({"log": log_format} if log_format else {})}
                                        for i, t in by_id.items()])}
    callbacks: list[tune.Callback] = (
        [_ProgressCallback(set(by_id), output)] if progress else [])
    if log_format == "tensorboard":
        callbacks.append(_ByPreferences())
    trainable = tune.with_resources(_trainable, {"cpu": 1})
    experiment = output / EXPERIMENT
    plan, planned = output / PLAN, sorted(by_id)
    same_plan = plan.is_file() and json.loads(plan.read_text()) == planned
    plan.write_text(json.dumps(planned) + "\n")
    if resume:
        for marker in experiment.glob(f"*/{FAILED}"):
            marker.unlink()
    def fresh() -> tune.Tuner:
        return tune.Tuner(
            trainable,
            param_space=space,
            tune_config=tune.TuneConfig(trial_dirname_creator=_trial_dirname, reuse_actors=True),
            run_config=tune.RunConfig(
                name=EXPERIMENT,
                storage_path=str(output),
                verbose=0,
                callbacks=callbacks,
                failure_config=tune.FailureConfig(max_failures=retries, fail_fast=False),
            ),
        )

    logging.getLogger("ray.tune").setLevel(logging.CRITICAL)  # failed trials: one line each, in trials.csv
    try:
        if resume and same_plan and tune.Tuner.can_restore(experiment):
            try:
                results = tune.Tuner.restore(
                    str(experiment), trainable=trainable, resume_unfinished=True, resume_errored=True
                ).fit()
            except (KeyError, ValueError, TypeError, EOFError, tune.TuneError) as exc:
                # Tune's saved state is damaged (a full disk, a kill mid-write): start the experiment
                # again; every kept trial replays from finished/ instead of rerunning
                log.warning("%s: cannot restore Ray Tune's state (%s); starting it again, finished trials "
                            "replay", experiment, type(exc).__name__)
                results = fresh().fit()
        else:
            results = fresh().fit()
    except (EOFError, OSError) as exc:  # Tune could not write or read back its own files
        full = shutil.disk_usage(output).free < 1 << 20
        reason = "no space left on device" if full else f"{type(exc).__name__}: {exc}"
        raise PbrlBenchError(f"{output}: Ray Tune stopped ({reason}); its finished trials are kept: "
                             "free space and run again with --resume") from None
    summary = collect(output, results)
    return RunSummary(summary[0], summary[1], time.perf_counter() - start)


def _forwarded_env() -> dict[str, str]:
    """Variables trial workers need to see the same datasets and plugins as the driver, and to
    allocate as it does (``models/allocator.py``)."""
    keys = ("PBRL_BENCH_DATA", "MINARI_DATASETS_PATH", "PYTHONPATH", forkserver.SERVER_VARIABLE,
            "PBRL_BENCH_MALLOC", *ENVIRONMENT)
    return {k: os.environ[k] for k in keys if k in os.environ}


CODE = ("pbrl_bench", "plugins", "pyproject.toml")
"""The paths of a checkout whose local changes make :func:`provenance` ``-dirty``."""


def provenance() -> dict[str, str]:
    """The source commit of the installed harness, with ``-dirty`` for local changes to its code
    (``pbrl_bench/``, ``plugins/``, ``pyproject.toml``; results and boards being written do not count)."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", *CODE], cwd=root,
            capture_output=True, text=True, check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return {"commit": "unknown"}
    return {"commit": commit + ("-dirty" if dirty else "")}


def time_breakdown(trials: pd.DataFrame, origins: dict[str, str]) -> dict[str, dict[str, dict[str, float]]]:
    """Where a run's time went: per included suite (``origins``: trial id -> suite name) and per
    ``"env strategy"``, the finished trials' count and summed seconds (``trial_s``, each trial's
    own time: trials side by side add up to more than the wall time). Trials whose time
    is unknown (their ``DONE`` marker predates recorded times) are counted apart, under ``untimed``."""
    done = trials[trials["status"] == "finished"]
    timed = done["time_s"].notna()
    groups = {"by_suite": done["trial_id"].map(origins).fillna("?"),
              "by_strategy": done["env"].astype(str) + " " + done["strategy"].astype(str)}
    return {
        name: {str(key): {"trials": int(len(rows)), "untimed": int((~timed[rows.index]).sum()),
                          "trial_s": round(float(rows["time_s"].sum()), 1)}
               for key, rows in done.groupby(keys, sort=False)}
        for name, keys in groups.items()
    }


def write_run_record(output: Path, command: list[str], wall_time_s: float | None, n_trials: int,
                     source: dict[str, str] | None = None, resumed: bool = False,
                     breakdown: dict[str, Any] | None = None, started_at: str | None = None,
                     datasets_s: float | None = None, overhead_s: float | None = None) -> None:
    """``run.json``: the command, commit (``source``: :func:`provenance` taken when the run
    started; the checkout may have moved on by its end), start, wall time and trial count of a run
    folder, the seconds spent building datasets before the run's clock started (``datasets_s``),
    the :func:`time_breakdown` of its trials when given, and the overhead per trial that makes the
    plan's model give the measured wall time (``overhead_s``, :func:`pbrl_bench.run.plan.fit_overhead`;
    ``run --dry-run`` estimates from it). A run writes it when it
    starts (``wall_time_s`` None: a run killed before its end keeps this record) and again when
    it ends; a record with the same ``started_at`` is this run's own and is replaced. A resumed
    run keeps the records of the runs before it, finished or interrupted, under ``earlier``
    (oldest first)."""
    path = Path(output) / "run.json"
    earlier: list[dict[str, Any]] = []
    if path.exists():
        try:
            previous = json.loads(path.read_text())
            earlier = previous.pop("earlier", [])
            if started_at is None or previous.get("started_at") != started_at:  # another run's
                earlier = [*earlier, previous] if resumed else []
        except (OSError, ValueError, AttributeError):  # a damaged record: this run's own is still written
            earlier = []
    record = {
        "command": " ".join(["pbrl-bench", *command]),
        **(source or provenance()),
        "started_at": started_at,
        "wall_time_s": None if wall_time_s is None else round(wall_time_s, 1),
        **({} if datasets_s is None else {"datasets_s": round(datasets_s, 1)}),
        **({} if overhead_s is None else {"overhead_s": overhead_s}),
        "trials": n_trials,
        "finished_at": None if wall_time_s is None else time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **(breakdown or {}),
    }
    if earlier:
        record["earlier"] = earlier
        record["pieces"] = pieces_wall_time(record)
    path.write_text(json.dumps(record, indent=2) + "\n")


def pieces_wall_time(record: dict[str, Any]) -> dict[str, float | int]:
    """A run folder's pieces (its ``earlier`` records and its own): how many, their wall times
    summed (``wall_time_s``; a piece killed before its end has none), how many lack one
    (``untimed``) and their dataset builds summed (``datasets_s``; older records have none)."""
    pieces = [*record.get("earlier", []), record]
    walls = [r.get("wall_time_s") for r in pieces]
    known = [float(w) for w in walls if w is not None]
    return {"count": len(walls), "wall_time_s": round(sum(known), 1), "untimed": len(walls) - len(known),
            "datasets_s": round(sum(float(r.get("datasets_s") or 0) for r in pieces), 1)}


def finished_trials(output: Path) -> set[str]:
    """Ids of the trials in a run folder whose outputs are complete (in Tune's folders or kept)."""
    return {p.parent.name for folder in (EXPERIMENT, FINISHED) for p in (Path(output) / folder).glob(f"*/{DONE}")}


def collect(output: Path, results) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Gather the finished trials' curves and every trial's status into the output folder: ``finished``,
    ``failed`` (with its error) or ``interrupted`` (the run stopped before it ended, e.g. on
    Ctrl-C; ``--resume`` runs it). A finished trial's ``time_s`` is the one its ``DONE`` marker
    records (:func:`trial_time`), so a trial replayed from its kept outputs keeps the seconds it took
    when it ran instead of the moment its replay takes; the others' is Ray Tune's."""
    curves, statuses = [], []
    for result in results:
        path = Path(result.path)
        # a trial whose worker never started has no config: its folder is named by its id
        trial = (result.config or {}).get("trial") or {"id": path.name, "config": {}}
        curve_file = path / "curve.csv"
        error = None if result.error is None else str(result.error).strip().splitlines()[-1]
        ok = error is None and (path / DONE).exists()
        config = {key: None for key in ("env", "dataset", "strategy", "seed")} | trial["config"]
        statuses.append(
            {"trial_id": trial["id"], "env": config["env"], "dataset": config["dataset"],
             "strategy": config["strategy"], "seed": config["seed"], "sealed": trial.get("sealed"),
             "status": "finished" if ok else "failed" if error else "interrupted", "error": error or "",
             "time_s": trial_time(path / DONE) if ok else (result.metrics or {}).get("time_total_s"),
             "path": str(path.relative_to(output))}
        )
        if ok:
            curves.append(pd.read_csv(curve_file).assign(trial_id=trial["id"]))
    curve_frame = (
        pd.concat(curves, ignore_index=True) if curves else pd.DataFrame(columns=[*CURVE_COLUMNS, "trial_id"])
    )
    curve_frame = curve_frame.sort_values(["env", "dataset", "strategy", "seed", "n_prefs"], kind="stable")
    trial_frame = pd.DataFrame(statuses).sort_values("trial_id", kind="stable")
    curve_frame.to_csv(output / "curves.csv", index=False)
    trial_frame.to_csv(output / "trials.csv", index=False)
    return curve_frame, trial_frame


class _ProgressCallback(tune.Callback):
    """A rich progress bar over a run folder's trials (``ids``: the trials of this run), updated from
    Tune's driver-side callbacks. The trials already finished in ``output`` are read when the run
    starts (``setup``, in this driver: a restored Tune run brings back the first run's pickled
    callback), and a finished trial that Tune reports again (a replay from its kept outputs) is not
    counted twice. The ETA is the trials still to end times this run's wall time per trial it ran
    (workers side by side included). Where stdout is not a terminal (a log file), each ended trial
    prints one line instead: ``[k/N] finished ID (F failed, ETA S s)``."""

    def __init__(self, ids: Iterable[str], output: Path):
        self.ids, self.output = frozenset(ids), Path(output)
        self.total = len(self.ids)
        self.finished: set[str] = set()
        self.done = self.failed = self.ended = 0
        self.started = time.monotonic()
        self.progress: Progress | None = None

    def __getstate__(self) -> dict:
        return {"ids": self.ids, "output": self.output, "total": self.total}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["ids"], state["output"])  # type: ignore[misc]

    def setup(self, stop: Any = None, num_samples: Any = None, total_num_samples: Any = None,
              **info: Any) -> None:
        self.started = time.monotonic()
        self.finished = set(self.ids & finished_trials(self.output))
        self.done, self.failed, self.ended = len(self.finished), 0, 0
        self.progress = Progress(
            TextColumn("[bold]trials"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[failed]} failed"), TimeElapsedColumn(), TextColumn("ETA {task.fields[eta]}"),
            TextColumn("{task.fields[last]}"),
        )
        self.task = self.progress.add_task("trials", total=self.total, completed=self.done, failed=0, last="",
                                           eta="?")
        self.progress.start()

    def on_trial_complete(self, iteration, trials, trial, **info) -> None:
        self._ended("finished", trial.config["trial"]["id"])

    def on_trial_error(self, iteration, trials, trial, **info) -> None:
        self.failed += 1
        self._ended("FAILED", trial.config["trial"]["id"])

    def eta(self) -> str:
        """Seconds left, from this run's wall time per ended trial ("?" before the first)."""
        if not self.ended:
            return "?"
        left = max(self.total - self.done - self.ended, 0)
        return f"{left * (time.monotonic() - self.started) / self.ended:.0f} s"

    def _ended(self, status: str, trial_id: str) -> None:
        """Advance the bar; where no live bar is drawn, print the ended trial's line."""
        assert self.progress is not None
        if trial_id in self.finished:  # a replay of a trial counted already
            return
        self.ended += 1
        eta = self.eta()
        last = trial_id if status == "finished" else f"{status} {trial_id}"
        self.progress.update(self.task, advance=1, failed=self.failed, last=last, eta=eta)
        if self.progress.console.is_terminal:
            return
        self.progress.console.print(f"[{self.done + self.ended}/{self.total}] {status} {trial_id} "
                                    f"({self.failed} failed, ETA {eta})", markup=False, highlight=False,
                                    soft_wrap=True)

    def on_experiment_end(self, trials, **info) -> None:
        if self.progress is not None:
            self.progress.stop()
