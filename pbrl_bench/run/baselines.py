"""Baselines from an archive: ``run --suite S --strategy MINE --baselines DIR`` runs MINE's trials only
and takes the suite's other strategies, and the references, from an archive of S (``results/NAME``).

An archive serves when, for every trial the suite would run for its own strategies and its
references under the same overrides (``--env``, ``--seeds``, ``--budget``, ``--labeller``,
``--reading``), it holds a finished trial of the same config (compared at the current code: a
field added since the archive ran takes its default), and when the current harness still gives one
archived trial per environment the archived curve (:func:`replay`; the cheapest by its archived
time): a change of code, dataset or reading that moves the baselines' curves is caught there, a
change that does not is harmless. Otherwise one line names what differs.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from pbrl_bench.api import registry
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.suite import REFERENCES_IGNORE
from pbrl_bench.run.archive import ran_as
from pbrl_bench.run.runner import DONE, FINISHED

COMPARED = ("n_prefs", "score", "value")
"""Curve columns a replayed trial must give exactly as archived."""


@dataclass(frozen=True)
class Baselines:
    """The archive ``folder``; ``trials``: this run's baseline and references configs, each with
    the archived trial folder holding it; ``commit``: the harness commit the archive ran at."""

    folder: Path
    trials: tuple[tuple[TrialConfig, Path], ...]
    commit: str

    def curves(self, readings: dict[str, str] | None = None) -> pd.DataFrame:
        """The archived curves of :attr:`trials` (each with its current ``trial_id``); ``readings``
        (env -> the ``readings`` column the current code writes, from :func:`replay`) replaces
        that column of the environment's rows: a reading added since the archive ran, at the
        default the replay showed to compute the same curve, names itself there too."""
        curves = pd.concat([pd.read_csv(path / "curve.csv").assign(trial_id=config.trial_id)
                            for config, path in self.trials], ignore_index=True)
        for env, described in (readings or {}).items():
            curves.loc[curves["env"] == env, "readings"] = described
        return curves


def _key(config: TrialConfig) -> str:
    """What makes two configs the same trial; references ignore what they do not read."""
    fields = config.to_dict()
    return json.dumps({**fields, **REFERENCES_IGNORE} if config.kind == "references" else fields, sort_keys=True)


def archived(folder: Path) -> dict[Path, TrialConfig]:
    """The archive's finished trials: folder -> config as the trial ran (:func:`archive.ran_as`:
    a reading or default added or changed since takes the value it had then), read at the current
    code (one it cannot read as a config of this code is left out, so it matches nothing)."""
    configs, envs = {}, {}
    for done in sorted((Path(folder) / FINISHED).glob(f"*/{DONE}")):
        try:
            config = TrialConfig.from_dict(yaml.safe_load((done.parent / "config.yaml").read_text()))
            if config.env not in envs:
                envs[config.env] = registry.environment(config.env)
            configs[done.parent] = ran_as(config, envs[config.env], done.parent / "curve.csv")
        except (OSError, TypeError, ValueError, PbrlBenchError, yaml.YAMLError):  # not of this code: unmatched
            continue
    return configs


def _differs(want: TrialConfig, have: list[TrialConfig]) -> str:
    """What keeps ``have`` (the archive's configs) from holding ``want``, in a few words."""
    same_env = [c for c in have if c.env == want.env]
    if not same_env:
        envs = sorted({c.env for c in have})
        return f"it holds no trial of environment {want.env} (it has {', '.join(envs) or 'none'})"
    same = [c for c in same_env if c.strategy == want.strategy]
    if not same:
        names = sorted({c.strategy for c in same_env})
        return (f"it holds no {want.strategy} trial on {want.env} (it has {', '.join(names)}): another suite "
                "definition")
    wanted = want.to_dict()

    def apart(config: TrialConfig) -> list[str]:
        return [k for k, v in config.to_dict().items() if wanted[k] != v and k != "seed"]

    closest = min(same, key=lambda c: (len(apart(c)), c.seed != want.seed))
    fields = apart(closest)
    if not fields:
        seeds = sorted({c.seed for c in same if not apart(c)})
        runs = seeds == list(range(seeds[0], seeds[-1] + 1))
        shown = f"{seeds[0]}–{seeds[-1]}" if runs else ", ".join(map(str, seeds))
        return f"it holds no seed {want.seed} of {want.strategy} on {want.env} (its seeds: {shown})"
    return f"its {want.strategy} trials on {want.env} differ in " + ", ".join(
        f"{k} (archive {getattr(closest, k)!r}, this run {wanted[k]!r})" for k in fields)


def match(folder: Path, wanted: list[TrialConfig]) -> Baselines:
    """The archived trials of ``wanted`` (the baselines' and references' configs of this run), or
    a one-line error naming the first that the archive cannot serve and what differs."""
    folder = Path(folder)
    if not (folder / FINISHED).is_dir():
        raise PbrlBenchError(f"--baselines {folder}: not a run archive (no {FINISHED}/ of trial configs; "
                             "`pbrl-bench archive RUN DEST` writes one)")
    configs = archived(folder)
    by_key = {_key(c): path for path, c in configs.items()}
    found = []
    for config in wanted:
        path = by_key.get(_key(config))
        if path is None:
            raise PbrlBenchError(f"--baselines {folder} cannot serve as the baselines of this run: "
                                 f"{_differs(config, list(configs.values()))}")
        found.append((config, path))
    record = folder / "run.json"
    commit = json.loads(record.read_text()).get("commit", "unknown") if record.is_file() else "unknown"
    return Baselines(folder, tuple(found), str(commit))


def _cheapest(baselines: Baselines) -> list[tuple[TrialConfig, Path]]:
    """Per environment, the archived strategy trial that took least time (``trials.csv``)."""
    times_path = baselines.folder / "trials.csv"
    times = (pd.read_csv(times_path).set_index("trial_id")["time_s"].to_dict() if times_path.is_file() else {})
    chosen: dict[str, tuple[float, TrialConfig, Path]] = {}
    for config, path in baselines.trials:
        if config.kind == "references":
            continue
        took = float(times.get(path.name, float("inf")))
        if config.env not in chosen or took < chosen[config.env][0]:
            chosen[config.env] = (took, config, path)
    return [(config, path) for _, config, path in chosen.values()]


def replay(baselines: Baselines, sealed: bool = True) -> dict[str, tuple[str, str]]:
    """Rerun one archived trial per environment at the current code and compare its curve with the
    archived one (:data:`COMPARED`, exactly, both read back from CSV): env -> (the replayed trial's
    id, the ``readings`` column it wrote now), or a one-line error naming the first curve that moved."""
    from pbrl_bench.trial.loop import run_trial

    replayed = {}
    for config, path in _cheapest(baselines):
        archived_curve = pd.read_csv(path / "curve.csv")
        with tempfile.TemporaryDirectory(prefix="pbrl-replay-") as scratch:
            run_trial(config, trial_dir=Path(scratch) / "trial", sealed=sealed)  # its run folder: scratch
            now = pd.read_csv(Path(scratch) / "trial" / "curve.csv")
        moved = "the checkpoints" if len(now) != len(archived_curve) else next(
            (c for c in COMPARED if c in archived_curve and not now[c].equals(archived_curve[c])), None)
        if moved:
            raise PbrlBenchError(
                f"--baselines {baselines.folder} cannot serve as the baselines of this run: the harness now gives "
                f"{config.trial_id} another curve than the archive's ({moved} differs; archived at commit "
                f"{baselines.commit[:12]}): rerun the suite's strategies, or run at that commit")
        replayed[config.env] = (config.trial_id, str(now["readings"].iloc[0]))
    return replayed
