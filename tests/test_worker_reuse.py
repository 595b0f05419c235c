"""Ray Tune reuses a trial's worker process for the next trial: each trial still writes into its own
folder, and its curve is the one it gives in a fresh process."""

from __future__ import annotations

import json

import pandas as pd

import pbrl_bench
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.run.runner import EXPERIMENT, run_trials


def test_a_reused_worker_runs_each_trial_in_its_own_folder_with_its_own_curve(tmp_path):
    trials = [TrialConfig(env="star-mdp", strategy="oprl-uniform", budget=4, batch_size=2, seed=s)
              for s in range(3)]
    summary = run_trials(trials, tmp_path / "run", workers=1, progress=False, sealed=False)
    assert (summary.trials["status"] == "finished").all()
    pids = set()
    for trial in trials:
        folder = tmp_path / "run" / EXPERIMENT / trial.trial_id
        assert (folder / "DONE").is_file(), trial.trial_id
        pids |= {json.loads(line)["pid"] for line in (folder / "result.json").read_text().splitlines()}
        fresh = pbrl_bench.run_trial(trial.to_dict(), trial_dir=tmp_path / "fresh" / trial.trial_id)
        ran = pd.read_csv(folder / "curve.csv")
        pd.testing.assert_frame_equal(ran, pd.read_csv(tmp_path / "fresh" / trial.trial_id / "curve.csv"))
        assert len(ran) == len(fresh)
    assert len(pids) < len(trials), "every trial had a worker process of its own"
