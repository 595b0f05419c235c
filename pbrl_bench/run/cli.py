"""The ``pbrl-bench`` command line."""

from __future__ import annotations

import argparse
import functools
import json
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.registry import KINDS
from pbrl_bench.experiment.config import TERMINATIONS
from pbrl_bench.models.allocator import keep_freed_memory

log = logging.getLogger("pbrl_bench")
PIPE_CLOSED = 1
"""Exit status when the reader of stdout went away (``| head``), as rich's own console ends then."""


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"pbrl-bench: error: {_one_line(message)}\n")


def _one_line(text: object) -> str:
    """``text`` with every character that is not printable (a line or form feed the user typed)
    escaped, so an error stays one line."""
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in str(text))


def _epsilon(text: str) -> float:
    """An argparse type: the leaderboard's gap ε, a number in (0, 100]."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value <= 100:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 100], got {text!r}")
    return value


def _seed(text: str) -> int:
    """An argparse type: a dataset seed, an integer in 0..2**32-1."""
    if not (text.strip().isascii() and text.strip().isdigit()) or int(text) >= 2**32:
        raise argparse.ArgumentTypeError(f"must be an integer in 0..2**32-1, got {text!r}")
    return int(text)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pbrl-bench", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("list", help="every installed plugin with its distribution")
    p.add_argument("--kind", choices=list(KINDS))
    p.add_argument("--json", action="store_true", help="machine-readable output")

    p = sub.add_parser("run", help="run a suite through Ray Tune")
    p.add_argument("--suite", required=True)
    p.add_argument("--env", action="append", help="keep only this environment (repeatable)")
    p.add_argument("--dataset", action="append",
                   help="keep only the experiments on this dataset (repeatable), e.g. all seeds of one first")
    p.add_argument("--strategy", action="append", help="run this strategy instead of the suite's (repeatable)")
    p.add_argument("--seeds", help="run seeds 0..N-1 (overrides the suite)")
    p.add_argument("--budget", help="preference budget of every trial (overrides the suite)")
    p.add_argument("--labeller", help="labeller of every trial (overrides the suite)")
    p.add_argument("--reading", action="append", default=[], metavar="NAME=VALUE",
                   help="a reading every trial takes, e.g. oracle_cut=feasible (repeatable; overrides the suite)")
    p.add_argument("--termination", choices=TERMINATIONS,
                   help="termination of every trial (overrides the suite and the environment's default)")
    p.add_argument("--learner", help="learner of every trial, with its default parameters (overrides the suite)")
    p.add_argument("--output", type=Path, help="run folder (default runs/SUITE, the name made file-safe)")
    p.add_argument("--address", help="an existing Ray cluster (default: RAY_ADDRESS, else local)")
    p.add_argument("--workers", help="CPUs of the local Ray (default: all)")
    p.add_argument("--epsilon", type=_epsilon, default=20.0, help="gap of the leaderboard (default 20)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run in --output")
    p.add_argument("--retries", help="restarts of a trial whose worker died (default 2)")
    p.add_argument("--force", action="store_true",
                   help="run even when the trials' estimated memory exceeds what this machine has available")
    p.add_argument("--dry-run", action="store_true",
                   help="print the plan (trials per environment and strategy, estimated wall time); run nothing")
    p.add_argument("--history", action="append", type=Path,
                   help="a run folder whose trial times the --dry-run estimate uses (repeatable; "
                        "default: the folders under runs/ and --output)")
    p.add_argument("--unsealed", action="store_true",
                   help="run strategies in the trial's process, for debugging (default: sealed workers)")
    p.add_argument("--log", choices=["tensorboard"],
                   help="also write each trial's score, value and the chosen pairs' u_P against N_p for "
                        "TensorBoard (OUTPUT/tune/TRIAL/events.out.tfevents.*)")
    p.add_argument("--baselines", type=Path, metavar="ARCHIVE",
                   help="with one --strategy: run its trials only, take the suite's strategies and references "
                        "from this archive of the suite (e.g. results/paper-tabular), and write OUTPUT/board.md")

    p = sub.add_parser("elicit", help="one trial in-process, e.g. a person answering (--labeller human-terminal)")
    p.add_argument("--env", required=True)
    p.add_argument("--strategy", required=True)
    p.add_argument("--labeller", required=True, help="e.g. human-terminal (a person) or any installed labeller")
    p.add_argument("--budget", required=True, help="preference budget")
    p.add_argument("--seed", default="0")
    p.add_argument("--dataset", default="paper")
    p.add_argument("--batch-size", help="queries per round (default: the environment's)")
    p.add_argument("--output", type=Path, help="run folder (default runs/elicit/TRIAL_ID)")
    p.add_argument("--resume", action="store_true", help="go on from the answers already in --output")
    p.add_argument("--unsealed", action="store_true",
                   help="run the strategy in this process, for debugging (default: a sealed worker)")

    p = sub.add_parser("datasets", help="offline datasets")
    dsub = p.add_subparsers(dest="action", required=True, parser_class=_Parser)
    b = dsub.add_parser("build", help="generate and cache a dataset")
    b.add_argument("env")
    b.add_argument("variant", nargs="?", default="paper")
    b.add_argument("--seed", type=_seed, default=0)

    p = sub.add_parser("leaderboard", help="(re)print the N_p-to-ε table of run folders")
    p.add_argument("dirs", nargs="+", type=Path, help="run folders or their archives")
    p.add_argument("--epsilon", type=_epsilon, default=20.0)
    p.add_argument("--budgets", default="", help="comma-separated N_p for the score-at-budget columns")
    p.add_argument("--out", type=Path, help="write OUT.md, OUT.csv and OUT-*.png (e.g. leaderboards/NAME)")
    p.add_argument("--reference-labeller", help="rank strategies against this labeller's order (robustness)")
    p.add_argument("--suite", help="only the trials of this suite (e.g. one part of a 'paper' run folder)")
    p.add_argument("--readings", type=Path, action="append", default=[], metavar="DIR",
                   help="with --claims: a run folder of the same suites under other readings (run --reading); "
                        "the board says which verdicts each flips, and writes readings.md beside OUT (repeatable)")
    p.add_argument("--claims", type=Path,
                   help="a claims file (leaderboards/paper-claims.yaml): write the scoreboard of the paper's "
                        "claims, each with a verdict, instead of the leaderboard")
    p = sub.add_parser("report", help="one self-contained HTML page of run folders' boards, openable offline")
    p.add_argument("dirs", nargs="+", type=Path, help="run folders or their archives (a run --baselines folder: "
                                                      "its board.md)")
    p.add_argument("--out", type=Path, required=True, help="the folder to write index.html into")
    p.add_argument("--epsilon", type=_epsilon, default=20.0)
    p.add_argument("--budgets", default="", help="comma-separated N_p for the score-at-budget columns")
    p.add_argument("--suite", help="only the trials of this suite")
    p.add_argument("--claims", type=Path, help="a claims file: the page adds the scoreboard with its verdicts")
    p = sub.add_parser("archive", help="copy a run folder's record and finished curves to a folder to commit")
    p.add_argument("run", type=Path, help="a run folder (runs/NAME)")
    p.add_argument("dest", type=Path, help="the archive (e.g. results/NAME; brought up to date if it exists)")
    return parser


def _archive(args) -> int:
    from pbrl_bench.run.archive import archive

    result = archive(args.run, args.dest)
    state = "complete" if result.complete else f"incomplete: {result.planned - result.trials} trials to go"
    print(f"{args.dest}: {result.trials} of {result.planned} planned trials ({state})")
    return 0


def _list(args) -> int:
    from pbrl_bench.api import registry

    rows = []
    for kind, plugins in registry.registry().items():
        if args.kind and kind != args.kind:
            continue
        for name, info in sorted(plugins.items()):
            row: dict[str, Any] = {"kind": kind, "name": name, "distribution": info.distribution,
                                   "version": info.version}
            if kind == "strategy":
                row["online"] = bool(getattr(info.factory, "online", False))
            if kind == "suite":
                from pbrl_bench.experiment.suite import expand, get_suite

                row["trials"] = len(expand(get_suite(name), check=False))
            rows.append(row)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table("kind", "name", "distribution", "version", "online", "trials")
    for row in rows:
        online = "" if "online" not in row else ("yes" if row["online"] else "no")
        table.add_row(row["kind"], row["name"], row["distribution"], row["version"], online,
                      str(row.get("trials", "")))
    Console().print(table)
    return 0


def _reading(text: str) -> tuple[str, str]:
    """``--reading NAME=VALUE`` -> (name, value), or a one-line error."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise PbrlBenchError(f"--reading must be NAME=VALUE (e.g. oracle_cut=feasible), got {text!r}")
    return name.strip(), value.strip()


def _run(args) -> int:
    from pbrl_bench.experiment import suite
    from pbrl_bench.experiment.config import check_positive_int, file_name
    from pbrl_bench.run.resources import check_memory
    from pbrl_bench.run.runner import RETRIES, lock_output, prepare_datasets

    chosen = suite.get_suite(args.suite)
    seeds = None if args.seeds is None else check_positive_int("--seeds", args.seeds)
    budget = None if args.budget is None else check_positive_int("--budget", args.budget)
    workers = None if args.workers is None else check_positive_int("--workers", args.workers)
    retries = RETRIES if args.retries is None else check_positive_int("--retries", args.retries, 100, minimum=0)
    readings = dict(_reading(text) for text in args.reading)
    with_origins = suite.expand_with_origins(chosen, envs=args.env, strategies=args.strategy, seeds=seeds,
                                             budget=budget, labeller=args.labeller, readings=readings,
                                             settings=_settings(args), datasets=args.dataset)
    trials = [trial for trial, _ in with_origins]
    origins = {trial.trial_id: origin for trial, origin in with_origins}
    output = args.output or Path("runs") / file_name(chosen.name)
    against = None
    if args.baselines is not None:
        against = _baselines_of(args, chosen, seeds, budget, readings)
        trials = [trial for trial in trials if trial.kind != "references"]  # the archive's serve
    if args.dry_run:
        from pbrl_bench.run.plan import describe, plan
        from pbrl_bench.run.runner import finished_trials

        folders = args.history or sorted({p.parent for p in Path("runs").glob("*/trials.csv")} | {output})
        done = finished_trials(output) if args.resume else set()
        todo = [trial for trial in trials if trial.trial_id not in done]
        print(f"suite {chosen.name}: {len(trials)} trials into {output}"
              + (f", {len(trials) - len(todo)} of them finished there: the plan is of the other {len(todo)}"
                 if args.resume else ""))
        print(describe(plan(todo, workers or os.cpu_count() or 1, folders)))
        return 0
    if not (args.force or args.address or os.environ.get("RAY_ADDRESS")):  # a cluster: its nodes' memory
        check_memory(trials, workers)
    # a dataset an environment cannot build is bad input: before any folder exists
    datasets_s = prepare_datasets(trials, output, workers)
    replayed = _replayed(args, against) if against is not None else {}
    with lock_output(output):
        try:
            status = _run_locked(args, chosen.name, trials, origins, output, workers, retries, datasets_s)
            if against is not None:
                _versus_board(args, output, against, replayed)
            return status
        except BrokenPipeError:
            raise
        except OSError as exc:  # disk full, a lost mount: finished trials are kept for --resume
            raise PbrlBenchError(
                f"{output}: {exc.strerror or exc}{f' ({exc.filename})' if exc.filename else ''}; its finished "
                "trials are kept: free space (or fix the folder) and run again with --resume"
            ) from None


def _settings(args) -> dict[str, str]:
    """``run --termination`` and ``--learner``: the settings every trial takes."""
    from pbrl_bench.experiment.suite import OVERRIDDEN

    return {name: getattr(args, name) for name in OVERRIDDEN if getattr(args, name) is not None}


def _baselines_of(args, chosen, seeds: int | None, budget: int | None, readings: dict[str, str]):
    """``run --baselines``: the archive's trials of the suite's other strategies and references
    under this run's overrides (``run.baselines.match``), or a one-line error."""
    from pbrl_bench.experiment.suite import expand
    from pbrl_bench.run import baselines

    if not args.strategy or len(args.strategy) != 1:
        raise PbrlBenchError(f"--baselines ranks one strategy: pass exactly one --strategy, got "
                             f"{len(args.strategy or [])}")
    wanted = [trial for trial in expand(chosen, envs=args.env, seeds=seeds, budget=budget, labeller=args.labeller,
                                        readings=readings, settings=_settings(args), datasets=args.dataset)
              if trial.strategy != args.strategy[0]]
    return baselines.match(args.baselines, wanted)


def _replayed(args, against) -> dict[str, tuple[str, str]]:
    """Replay one archived trial per environment (``run.baselines.replay``) and say so."""
    from pbrl_bench.run import baselines

    replayed = baselines.replay(against, sealed=not args.unsealed)
    print(f"baselines: {len(against.trials)} trials of {against.folder} (commit {against.commit[:12]}); "
          f"{', '.join(trial for trial, _ in replayed.values())} replayed to the archived curve")
    return replayed


def _versus_board(args, output: Path, against, replayed: dict[str, tuple[str, str]]) -> None:
    """Write ``OUTPUT/board.md`` (the verdicts of the strategy against the baselines, then the
    leaderboard and the aggregates of both), ``board.csv`` (the verdicts) and ``board-*.png``."""
    import pandas as pd

    from pbrl_bench.report import aggregates, leaderboard, versus
    from pbrl_bench.report.plots import plot_curves
    from pbrl_bench.run.runner import provenance

    if not (output / "curves.csv").is_file():
        return
    mine = pd.read_csv(output / "curves.csv")
    readings = {env: described for env, (_, described) in replayed.items()}
    curves = pd.concat([against.curves(readings), mine], ignore_index=True)
    table = versus.versus(curves, args.strategy[0], args.epsilon)
    out = output / "board"
    pngs = plot_curves(curves, out) + aggregates.plot_profiles(curves, out)
    ran = json.loads((output / "run.json").read_text()) if (output / "run.json").is_file() else {}
    header = [f"# {args.strategy[0]} against {against.folder}", "", "Produced by:", "",
              f"- `{ran.get('command', 'pbrl-bench run')}` at commit `{ran.get('commit', 'unknown')}`: "
              f"{mine['trial_id'].nunique()} trials of {args.strategy[0]}",
              f"- the baselines and references: {len(against.trials)} trials of `{against.folder}`, archived at "
              f"commit `{against.commit}`, their `readings` column as the replay writes it",
              f"- `pbrl-bench {' '.join(sys.argv[1:])}` at commit `{provenance()['commit']}`, which wrote this "
              "board, replayed to the archived curve "
              + ", ".join(f"`{trial}`" for trial, _ in replayed.values()), ""]
    board = (versus.to_markdown(table, args.strategy[0], args.epsilon) + "\n"
             + leaderboard.page(curves, args.epsilon) + "\n" + aggregates.to_markdown(curves))
    (output / "board.md").write_text("\n".join([*header, board, *(f"![{p.stem}]({p.name})" for p in pngs), ""]))
    table.to_csv(output / "board.csv", index=False)
    print(versus.to_markdown(table, args.strategy[0], args.epsilon))
    print(f"board of {args.strategy[0]} against {against.folder}: {output / 'board.md'}")


def _overhead(args, trials, ran: set[str], result, workers: int | None) -> float | None:
    """This piece's overhead per trial (:func:`pbrl_bench.run.plan.fit_overhead`) from the finished
    trials it ran, in the run's order; None on a cluster (its workers are not this machine's) and
    for an interrupted piece (its wall time holds trials that never ended, so fitting it to the
    finished ones alone would charge their time to the overhead)."""
    import pandas as pd

    from pbrl_bench.run.plan import fit_overhead

    if args.address or os.environ.get("RAY_ADDRESS"):
        return None
    times = result.trials.set_index("trial_id")
    if (times.loc[times.index.isin(ran), "status"] == "interrupted").any():
        return None
    seconds = [float(times.at[t.trial_id, "time_s"]) for t in trials if t.trial_id in ran
               and t.trial_id in times.index and times.at[t.trial_id, "status"] == "finished"
               and pd.notna(times.at[t.trial_id, "time_s"])]
    return fit_overhead(seconds, min(workers or os.cpu_count() or 1, max(len(seconds), 1)), result.wall_time_s)


def _run_locked(args, suite_name: str, trials, origins: dict[str, str], output: Path, workers: int | None,
                retries: int, datasets_s: float) -> int:
    """``run`` once ``output`` is this process's alone."""
    from pbrl_bench.report import leaderboard
    from pbrl_bench.run.runner import finished_trials, provenance, run_trials, time_breakdown, write_run_record

    ran = {t.trial_id for t in trials} - finished_trials(output)  # the trials this piece runs
    if args.resume:
        missing = ran
        if not missing and (Path(output) / "curves.csv").exists():
            print(f"nothing to resume: all {len(trials)} trials in {output} already finished")
            return 0
        print(f"resuming {output}: {len(missing)} of {len(trials)} trials to run")
    log.info("suite %s: %d trials into %s", suite_name, len(trials), output)
    source, started = provenance(), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    write_run_record(output, sys.argv[1:], None, len(trials), source, resumed=args.resume, started_at=started,
                     datasets_s=datasets_s)
    result = run_trials(trials, output, address=args.address, workers=workers, resume=args.resume,
                        retries=retries, sealed=not args.unsealed, log_format=args.log)
    write_run_record(output, sys.argv[1:], result.wall_time_s, len(trials), source, resumed=args.resume,
                     breakdown=time_breakdown(result.trials, origins), started_at=started, datasets_s=datasets_s,
                     overhead_s=_overhead(args, trials, ran, result, workers))
    if len(result.curves):  # no board when no trial finished (the failures are listed below)
        board = leaderboard.page(result.curves, args.epsilon) + "\n" + _aggregates(result.curves)
        (Path(output) / "leaderboard.md").write_text(board)
        print(board)
    failed = result.trials[result.trials["status"] == "failed"]
    stopped = int((result.trials["status"] == "interrupted").sum())
    print(
        f"{(result.trials['status'] == 'finished').sum()}/{len(result.trials)} trials finished in "
        f"{result.wall_time_s:.1f} s; outputs in {output}"
        + (f"; {stopped} interrupted before they ended (run again with --resume)" if stopped else "")
    )
    for _, row in failed.iterrows():
        print(f"FAILED {row.trial_id}: {row.error}", file=sys.stderr)
    return 1 if len(failed) else 0


def _elicit(args) -> int:
    """One trial in-process; a person's (``interactive``) labeller keeps its answers in the run folder."""
    import functools

    import pandas as pd

    from pbrl_bench.api import registry
    from pbrl_bench.experiment.config import TrialConfig, check_positive_int
    from pbrl_bench.experiment.datasets import check_variant
    from pbrl_bench.report import leaderboard
    from pbrl_bench.report.plots import plot_curves
    from pbrl_bench.trial.loop import run_trial

    budget = check_positive_int("--budget", args.budget)
    batch_size = None if args.batch_size is None else check_positive_int("--batch-size", args.batch_size)
    if not args.seed.isdigit():
        raise PbrlBenchError(f"--seed must be a non-negative integer, got {args.seed!r}")
    env = registry.environment(args.env)
    check_variant(env, args.dataset)
    registry.get("strategy", args.strategy)
    factory = registry.get("labeller", args.labeller).factory
    fields = dict(env=args.env, budget=budget, seed=int(args.seed), dataset=args.dataset, batch_size=batch_size)
    config = TrialConfig(strategy=args.strategy, labeller=args.labeller, **fields)
    output = args.output or Path("runs") / "elicit" / config.trial_id
    answers = output / "answers.jsonl"
    if answers.exists() and not args.resume:
        raise PbrlBenchError(f"{output} already holds answers; pass --resume to go on from them, "
                             "or choose another --output")
    output.mkdir(parents=True, exist_ok=True)
    plugins, made = None, []
    if getattr(factory, "interactive", False):
        person = functools.partial(factory, answers=answers, environment=env, budget=budget)

        def make(**params: Any) -> Any:
            made.append(person(**params))
            return made[-1]

        plugins = {"labeller": make}
        print(f"{config.trial_id}: answers are kept in {answers} as they are given")
    try:
        curve = run_trial(config, trial_dir=output / "trial", plugins=plugins, sealed=not args.unsealed)
    finally:
        for labeller in made:
            getattr(labeller, "close", lambda: None)()
    refs = run_trial(TrialConfig(strategy="references", kind="references", **fields),
                     trial_dir=output / "references", sealed=not args.unsealed)
    curves = pd.concat([curve, refs], ignore_index=True)
    curves.to_csv(output / "curves.csv", index=False)
    board = leaderboard.page(curves)
    (output / "leaderboard.md").write_text(board)
    plot_curves(curves, output / "elicit")
    print(board)
    print(f"finished: {curve['n_prefs'].iloc[-1]} preferences, final score {curve['score'].iloc[-1]:.1f}; "
          f"outputs in {output}")
    return 0


def _datasets(args) -> int:
    from pbrl_bench.api import registry
    from pbrl_bench.experiment.datasets import data_dir, dataset_id, ensure_dataset

    env = registry.environment(args.env)
    dataset = ensure_dataset(env, args.variant, args.seed)
    ds_id = dataset_id(env.name, args.variant, args.seed, env.dataset_tag(args.variant))
    print(f"{ds_id}: {dataset.total_episodes} episodes, "
          f"{dataset.total_steps} steps in {data_dir()}")
    return 0


def _folder_curves(folder: Path, notes: list[str]) -> tuple[Any, list[dict[str, Any]]]:
    """The curves of one run folder or archive (its finished trials, when it has no
    ``curves.csv`` yet, noting in ``notes`` how many of its trials are missing) and its run
    record (none, or one)."""
    import pandas as pd

    from pbrl_bench.run.archive import with_recorded_readings
    from pbrl_bench.run.runner import DONE, EXPERIMENT, FINISHED, PLAN, finished_trials

    path = folder / "curves.csv"
    frames = []
    if path.exists():
        frames.append(pd.read_csv(path))
    elif (folder / EXPERIMENT).is_dir() or (folder / FINISHED).is_dir():
        # a run still going or interrupted, or the archive of one: its finished trials
        done = sorted(finished_trials(folder))
        if not done:
            raise PbrlBenchError(f"{folder}: no finished trial yet")
        frames += [pd.read_csv(folder / (FINISHED if (folder / FINISHED / trial / DONE).exists()
                                         else EXPERIMENT) / trial / "curve.csv").assign(trial_id=trial)
                   for trial in done]
        counted, earlier = len(done), ""
        if (folder / PLAN).is_file():  # the plan of the folder's latest run: count its trials only
            planned = set(json.loads((folder / PLAN).read_text()))
            counted, total, which = len(planned & set(done)), len(planned), "planned"
            if len(done) > counted:
                earlier = f" It also holds {len(done) - counted} finished trials of its earlier runs."
        elif (folder / EXPERIMENT).is_dir():
            total, which = sum(1 for p in (folder / EXPERIMENT).iterdir() if p.is_dir()), "started"
        else:
            total, which = len(done), "archived"
        notes.append(f"- `{folder}` is incomplete: {counted} of its {total} {which} trials had "
                     f"finished when this was written.{earlier}")
    else:
        raise PbrlBenchError(f"{folder}: no curves.csv (is it a pbrl-bench run folder?)")
    record = [json.loads((folder / "run.json").read_text())] if (folder / "run.json").exists() else []
    return with_recorded_readings(pd.concat(frames, ignore_index=True)), record


def _folders_curves(dirs: list[Path], records: list[dict[str, Any]], notes: list[str],
                    current_ids: bool) -> list[Any]:
    """Each folder's curves (:func:`_folder_curves`), its run record appended to ``records``; with
    ``current_ids`` its trials renamed to the ids the current code gives them (to match suites by
    id), folder by folder: two folders can hold one id that ran under different code."""
    frames = []
    for folder in dirs:
        frame, record = _folder_curves(folder, notes)
        if current_ids:
            frame["trial_id"] = frame["trial_id"].replace(_current_ids([folder]))
        frames.append(frame)
        records += record
    return frames


def _leaderboard(args) -> int:
    from pbrl_bench.report import leaderboard, scoreboard

    records: list[dict[str, Any]] = []
    notes: list[str] = []
    folders = _folders_curves(args.dirs, records, notes, bool(args.suite or args.claims))
    try:
        budgets = tuple(int(b) for b in args.budgets.split(",") if b.strip())
    except ValueError:
        raise PbrlBenchError(f"--budgets must be comma-separated integers, got {args.budgets!r}") from None
    curves = leaderboard.first_folder_wins(folders)
    if args.suite:
        curves = scoreboard.of_trials(curves, _suite_trials(args.suite))
        if curves.empty:
            raise PbrlBenchError(f"no curves of suite {args.suite!r} in {', '.join(map(str, args.dirs))}")
    if args.claims:
        return _scoreboard(args, curves, records, notes)
    board = leaderboard.page(curves, args.epsilon, budgets, args.reference_labeller) + "\n" + _aggregates(curves)
    print(board)
    if args.out:
        from pbrl_bench.report.plots import plot_accuracies, plot_curves, plot_robustness, plot_sweeps

        args.out.parent.mkdir(parents=True, exist_ok=True)
        pngs = (plot_curves(curves, args.out) + plot_sweeps(curves, args.out, args.epsilon)
                + plot_accuracies(curves, args.out) + plot_robustness(curves, args.out, args.epsilon)
                + _aggregates_written(curves, args.out))
        header = _produced_by(args, records, notes)
        plots = [f"![{p.stem}]({p.name})" for p in pngs]
        args.out.with_suffix(".md").write_text("\n".join([*header, "", board, *plots, ""]))
        leaderboard.summary(curves, args.epsilon, budgets).to_csv(args.out.with_suffix(".csv"), index=False)
        leaderboard.paired(curves, args.epsilon).to_csv(args.out.with_name(f"{args.out.name}-paired.csv"),
                                                        index=False)
        robust = leaderboard.robustness(curves, args.epsilon)
        if not robust.empty:
            robust.to_csv(args.out.with_name(f"{args.out.name}-robustness.csv"), index=False)
    return 0


def _aggregates(curves) -> str:
    """The aggregates section of a board (IQM, probability of improvement; ``report.aggregates``)."""
    from pbrl_bench.report import aggregates

    return aggregates.to_markdown(curves)


def _aggregates_written(curves, out: Path) -> list[Path]:
    """Write ``OUT-aggregates.csv`` (IQM per labeller and strategy), ``OUT-improvement.csv``
    (P(X > Y) per task and over all) and ``OUT-profiles*.png``; return the PNGs."""
    from pbrl_bench.report import aggregates

    table = aggregates.iqm_table(curves)
    if table.empty:
        return []
    table.to_csv(out.with_name(f"{out.name}-aggregates.csv"), index=False)
    aggregates.improvement_table(curves).to_csv(out.with_name(f"{out.name}-improvement.csv"), index=False)
    return aggregates.plot_profiles(curves, out)


def _report(args) -> int:
    """``report``: one HTML page (``OUT/index.html``) of the boards of ``dirs``: the ``board.md`` of
    each folder that holds one (``run --baselines``), then the scoreboard (``--claims``) and the
    leaderboard of the other folders pooled, as ``leaderboard`` writes them."""
    import argparse
    import contextlib
    import io
    import tempfile

    from pbrl_bench.report import html

    own = [folder for folder in args.dirs if (folder / "board.md").is_file()]
    pooled = [folder for folder in args.dirs if folder not in own]
    sections = [((folder / "board.md").read_text(encoding="utf-8"), folder) for folder in own]
    with tempfile.TemporaryDirectory(prefix="pbrl-report-") as scratch:
        boards = [*(["scoreboard"] if args.claims else []), "leaderboard"] if pooled else []
        for name in boards:
            chosen = argparse.Namespace(dirs=pooled, epsilon=args.epsilon, budgets=args.budgets, suite=args.suite,
                                        reference_labeller=None, readings=[], out=Path(scratch) / name,
                                        claims=args.claims if name == "scoreboard" else None)
            with contextlib.redirect_stdout(io.StringIO()):
                _leaderboard(chosen)
            text = (Path(scratch) / f"{name}.md").read_text(encoding="utf-8")
            sections.append((text.replace(f"--out {Path(scratch) / name}", f"--out {name}"), Path(scratch)))
        title = "pbrl-bench report: " + ", ".join(map(str, args.dirs))
        text = html.page(title, sections)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "index.html").write_text(text, encoding="utf-8")
    print(f"{args.out / 'index.html'}: {len(sections)} boards, {text.count('data:image/png')} plots, "
          f"{len(text) / 1e6:.1f} MB")
    return 0


def _produced_by(args, records: list[dict[str, Any]], notes: list[str]) -> list[str]:
    """The header of a written board: the runs behind it and the command that wrote it, with the
    commit it ran at."""
    from pbrl_bench.run.runner import pieces_wall_time, provenance

    header = [f"# {args.out.name}", "", "Produced by:", ""]
    for last in records:
        for record in [*last.get("earlier", []), last]:
            wall = record.get("wall_time_s")
            ended = (f"wall time {wall:.0f} s" if wall is not None
                     else f"interrupted (started {record.get('started_at')}; its finished trials were kept)")
            if (record.get("datasets_s") or 0) >= 1:
                ended += f", after {record['datasets_s']:.0f} s building datasets"
            header.append(f"- `{record['command']}` at commit `{record['commit']}`, {record['trials']} trials, "
                          f"{ended}")
        if last.get("earlier"):
            pieces = pieces_wall_time(last)
            untimed = f", {pieces['untimed']} of them of unknown wall time" if pieces["untimed"] else ""
            built = f", plus {pieces['datasets_s']:.0f} s building datasets" if pieces["datasets_s"] >= 1 else ""
            header.append(f"  - the {pieces['count']} pieces above: wall time {pieces['wall_time_s']:.0f} s "
                          f"together{built}{untimed}")
    header.append(
        f"- `pbrl-bench leaderboard {' '.join(map(str, args.dirs))} --epsilon {args.epsilon:g}"
        + (f" --budgets {args.budgets}" if args.budgets else "")
        + (f" --reference-labeller {args.reference_labeller}" if args.reference_labeller else "")
        + (f" --suite {args.suite}" if args.suite else "")
        + (f" --claims {args.claims}" if args.claims else "")
        + "".join(f" --readings {folder}" for folder in getattr(args, "readings", None) or ())
        + f" --out {args.out}` at commit `{provenance()['commit']}`"
    )
    return header + notes


def _current_ids(folders: list[Path]) -> dict[str, str]:
    """Finished trials' ids in ``folders`` -> the id their config has at the current code (a field
    added since they ran takes its default, which changes the hash; a reading added since takes
    the value it had then, and a setting whose default changed since its recorded value,
    :func:`pbrl_bench.run.archive.ran_as`); configs it cannot read keep theirs."""
    import yaml

    from pbrl_bench.api import registry
    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.run.archive import ran_as
    from pbrl_bench.run.runner import FINISHED

    ids, envs = {}, {}
    for path in (p for folder in folders for p in (folder / FINISHED).glob("*/config.yaml")):
        try:
            config = TrialConfig.from_dict(yaml.safe_load(path.read_text()))
            if config.env not in envs:
                envs[config.env] = registry.environment(config.env)
            env = envs[config.env]
            ids[path.parent.name] = ran_as(config, env, path.parent / "curve.csv").trial_id
        except (PbrlBenchError, TypeError, ValueError, yaml.YAMLError):
            continue
    return ids


def _suite_trials(name: str, readings: dict[str, str] | None = None) -> set[str]:
    """The ids of suite ``name``'s trials run under ``readings``, as ``run --reading`` runs them (a
    setting among them, ``experiment.suite.OVERRIDDEN``, as ``run --termination`` or
    ``--learner`` sets it)."""
    from pbrl_bench.experiment.suite import OVERRIDDEN, expand, get_suite

    chosen = dict(readings or {})
    settings = {k: chosen.pop(k) for k in OVERRIDDEN if k in chosen}
    return {t.trial_id for t in expand(get_suite(name), readings=chosen, settings=settings)}


def _reading_boards(args, claims: dict[str, Any], records: list[dict[str, Any]],
                    notes: list[str]) -> dict[str, Any]:
    """Per reading, labelled by the readings its ``--readings`` folders ran under, one scoreboard of
    all those folders' curves (a reading run on two environments, in two folders, is one board):
    their trials sorted into the claims' suites by the ids those readings give them."""
    import pandas as pd

    from pbrl_bench.experiment.readings import describe
    from pbrl_bench.report import readings_board, scoreboard

    grouped: dict[str, tuple[dict[str, str], list[Any]]] = {}
    for folder in args.readings:
        curves, record = _folder_curves(folder, notes)
        curves["trial_id"] = curves["trial_id"].replace(_current_ids([folder]))
        records += record
        chosen = readings_board.overrides(curves)
        if not chosen:
            raise PbrlBenchError(f"--readings {folder}: its curves name no reading other than the defaults")
        grouped.setdefault(describe(chosen), (chosen, []))[1].append(curves)
    return {label: scoreboard.scoreboard(pd.concat(parts, ignore_index=True), claims, args.epsilon,
                                         functools.partial(_suite_trials, readings=chosen))
            for label, (chosen, parts) in grouped.items()}


def _scoreboard(args, curves, records: list[dict[str, Any]], notes: list[str]) -> int:
    """``leaderboard --claims``: the paper's claims beside ours, printed, and with ``--out``
    written to ``OUT.md`` and ``OUT.csv``, and the verdicts alone into the block of ``OUT``'s
    verdicts in the ``README.md`` beside it, where it has one (:func:`scoreboard.markers`)."""
    from pbrl_bench.report import scoreboard
    from pbrl_bench.report.leaderboard import MIN_SEEDS

    claims = scoreboard.load_claims(args.claims)
    board = scoreboard.scoreboard(curves, claims, args.epsilon, _suite_trials)
    variants = _reading_boards(args, claims, records, notes)
    if variants:
        from pbrl_bench.report import readings_board

        board["readings"] = readings_board.dependence(board, variants)
    table = scoreboard.to_markdown(board)
    print(table)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        intro = ["", "Each claim of the paper beside ours, on each measure it names. A comparison holds when "
                 "the 95% bootstrap CI of its per-seed difference lies on the paper's side of 0 (of the "
                 "tolerance, for a *no_worse* claim); `N_p` counts a seed that never reached the target as "
                 "its budget. A comparison is *inconclusive* when it pairs fewer than "
                 f"{MIN_SEEDS} seeds, or when it counts `N_p` to {100 - args.epsilon:g} on a dataset whose "
                 f"`pi-star-offline` scores below {100 - args.epsilon:g} on average. A claim is *reproduced* "
                 "when all its comparisons hold; when one fails, *partly* if another holds and *not* if none "
                 "does; otherwise *inconclusive* when one is; *not run* without the curves or the measure it "
                 "needs. Every number below comes from the run folders named above, the paper's from the "
                 "claims file. Each CI is its own 2000-draw bootstrap, so its ends can differ from the "
                 "detailed page's by a point.", ""]
        from pbrl_bench.report import aggregates

        profiles = [f"![{p.stem}]({p.name})" for p in _aggregates_written(curves, args.out)]
        per_claim = aggregates.claim_table(curves, claims, args.epsilon, _suite_trials)
        per_claim.to_csv(args.out.with_name(f"{args.out.name}-claims-improvement.csv"), index=False)
        args.out.with_suffix(".md").write_text("\n".join([*_produced_by(args, records, notes), *intro, table,
                                                          aggregates.claims_markdown(per_claim),
                                                          _aggregates(curves), *profiles, ""]))
        board.to_csv(args.out.with_suffix(".csv"), index=False)
        if variants:
            flipped = readings_board.flips(board, variants)
            page = ["", "Which verdicts of the scoreboard a reading other than the default flips: each folder "
                    "passed with `--readings` is judged alone, on the trials its readings give the claims' "
                    "suites, and its verdicts are set beside the default ones (`readings` column of "
                    f"[{args.out.name}.md]({args.out.name}.md)).", "",
                    readings_board.to_markdown(flipped, list(variants))]
            (args.out.parent / "readings.md").write_text("\n".join([*_produced_by(args, records, notes), *page]))
            flipped.to_csv(args.out.parent / "readings.csv", index=False)
        readme = args.out.parent / "README.md"
        if readme.is_file():
            text = readme.read_text(encoding="utf-8")
            block = scoreboard.with_block(text, args.out.name, scoreboard.verdict_table(board))
            if block != text:
                readme.write_text(block, encoding="utf-8")
    return 0


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    handlers = {"list": _list, "run": _run, "elicit": _elicit, "datasets": _datasets, "leaderboard": _leaderboard,
                "archive": _archive, "report": _report}
    try:
        try:
            args = _parser().parse_args(argv)
        except SystemExit as exc:  # --help, or a usage error already printed
            status = exc.code if isinstance(exc.code, int) else 0
        else:
            keep_freed_memory()  # here for the trials run in this process; checks PBRL_BENCH_MALLOC early
            status = handlers[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's last flush
        return status
    except PbrlBenchError as exc:
        print(f"pbrl-bench: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _drop_stdout()
        return PIPE_CLOSED
    except OSError as exc:  # a folder that cannot be written (permissions, disk full): one line
        where = f": {exc.filename}" if exc.filename else ""
        print(f"pbrl-bench: error: {_one_line(exc.strerror or exc)}{_one_line(where)}", file=sys.stderr)
        return 2


def _drop_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's last flush finds no closed pipe."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file descriptor (a test's capture)
        pass


if __name__ == "__main__":
    sys.exit(main())
