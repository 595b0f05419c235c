"""``run --dry-run``: the plan of a suite and its estimated wall time."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.run import cli
from pbrl_bench.run.plan import committed_figures, committed_overhead, fit_overhead, makespan, plan


def test_makespan_starts_each_trial_on_the_first_free_worker():
    assert makespan([], 2) == 0
    assert makespan([3, 1, 1, 1], 2) == 3  # 3 | 1+1+1
    assert makespan([1, 1, 1, 3], 2) == 4  # the long one starts last
    assert makespan([5, 5, 5], 1) == 15 and makespan([5, 5, 5], 3) == 5


def fake_run(folder: Path, rows: list[tuple[str, str, int, float]]) -> Path:
    """A run folder with finished trials (env, strategy, budget, seconds) of dataset ``paper``."""
    records = []
    for k, (env, strategy, budget, seconds) in enumerate(rows):
        trial_id = f"{env}_{strategy}_{k}"
        (folder / "finished" / trial_id).mkdir(parents=True)
        (folder / "finished" / trial_id / "config.yaml").write_text(yaml.safe_dump({"budget": budget}))
        records.append({"trial_id": trial_id, "env": env, "dataset": "paper", "strategy": strategy, "seed": k,
                        "status": "finished", "error": "", "time_s": seconds, "path": ""})
    records.append({**records[-1], "trial_id": "broken", "status": "failed", "time_s": 1e6})
    pd.DataFrame(records).to_csv(folder / "trials.csv", index=False)
    return folder


def test_a_trial_is_estimated_from_earlier_runs_scaled_by_its_budget(tmp_path: Path):
    folder = fake_run(tmp_path, [("star-mdp", "sim-oprl", 40, 10.0), ("star-mdp", "sim-oprl", 40, 20.0),
                                 ("star-mdp", "references", 40, 4.0)])
    trials = [TrialConfig(env="star-mdp", strategy="sim-oprl", budget=80, seed=0),
              TrialConfig(env="star-mdp", strategy="references", kind="references", budget=40, seed=0),
              TrialConfig(env="star-mdp", strategy="sim-oprl", budget=40, seed=1, dataset="size-5"),
              TrialConfig(env="star-mdp", strategy="no-such-thing", budget=40, seed=0)]
    result = plan(trials, 2, [folder])
    assert result.trials["seconds"].tolist()[:3] == [30.0, 4.0, 15.0]  # 15 s at 40, doubled; not scaled
    assert result.trials["source"].tolist()[:3] == ["earlier runs"] * 3  # the third by (env, strategy)
    assert result.trials.loc[3, "source"] in ("committed figures", "unknown")
    known = [seconds + result.overhead_s for seconds in result.trials["seconds"].dropna()]
    assert result.overhead_s == committed_overhead()  # the folder's run recorded none
    assert result.wall_time_s == pytest.approx(makespan(known, 2)) and result.wall_time_s >= 30.0


def test_the_overhead_fitted_to_a_run_gives_back_its_wall_time():
    seconds = [3.0, 1.0, 1.0, 1.0, 2.0]
    wall = makespan([s + 2.5 for s in seconds], 2)
    assert fit_overhead(seconds, 2, wall) == pytest.approx(2.5, abs=0.02)
    assert fit_overhead(seconds, 2, 1.0) == 0.0  # the trials alone take longer: no overhead
    assert fit_overhead([], 2, 10.0) is None


def test_the_plan_adds_the_median_overhead_its_folders_recorded(tmp_path: Path):
    folders = []
    for k, (own, earlier) in enumerate([(4.0, [1.0]), (9.0, [])]):
        folder = fake_run(tmp_path / f"run{k}", [("star-mdp", "sim-oprl", 40, 10.0)])
        record = {"overhead_s": own, "earlier": [{"overhead_s": o} for o in earlier]}
        (folder / "run.json").write_text(json.dumps(record))
        folders.append(folder)
    result = plan([TrialConfig(env="star-mdp", strategy="sim-oprl", budget=40, seed=s) for s in range(3)], 2,
                  folders)
    assert result.overhead_s == 4.0  # the median of 1, 4 and 9
    assert result.wall_time_s == pytest.approx(makespan([14.0] * 3, 2))


def test_the_committed_figures_name_an_overhead_per_trial():
    assert committed_overhead() > 0


def test_an_archives_earlier_pieces_are_timed_by_their_done_markers(tmp_path: Path):
    from pbrl_bench.run.plan import recorded_times

    folder = fake_run(tmp_path, [("star-mdp", "sim-oprl", 40, 10.0)])  # the latest piece's trials.csv
    earlier = {"hc_0": {"time_s": 300.0}, "hc_1": {"time_s": 500.0}, "old": {}}  # "old": a marker without time
    for trial_id, marker in earlier.items():
        (folder / "finished" / trial_id).mkdir()
        (folder / "finished" / trial_id / "config.yaml").write_text(yaml.safe_dump(
            {"env": "halfcheetah", "dataset": "medium", "strategy": "sim-oprl", "budget": 50}))
        (folder / "finished" / trial_id / "DONE").write_text(json.dumps(marker) if marker else "")
    times = recorded_times([folder])
    assert sorted(times["time_s"]) == [10.0, 300.0, 500.0]
    halfcheetah = times[times["env"] == "halfcheetah"]
    assert set(halfcheetah["dataset"]) == {"medium"} and set(halfcheetah["budget"]) == {50.0}
    estimate = plan([TrialConfig(env="halfcheetah", strategy="sim-oprl", dataset="medium", budget=100, seed=0)],
                    1, [folder])
    assert estimate.trials["seconds"].tolist() == [800.0]  # 400 s at budget 50, doubled
    assert estimate.trials["source"].tolist() == ["earlier runs"]


def test_a_trial_is_estimated_only_from_trials_of_its_own_learner(tmp_path: Path):
    from pbrl_bench.run.plan import recorded_times

    folder = fake_run(tmp_path, [("star-mdp", "sim-oprl", 40, 10.0)])  # its config names no learner
    (folder / "finished" / "ppo").mkdir()
    (folder / "finished" / "ppo" / "config.yaml").write_text(yaml.safe_dump(
        {"env": "star-mdp", "dataset": "paper", "strategy": "sim-oprl", "budget": 40, "learner": "sb3-ppo"}))
    (folder / "finished" / "ppo" / "DONE").write_text(json.dumps({"time_s": 500.0}))
    assert sorted(recorded_times([folder])["learner"]) == ["sb3-ppo", "tabular-dp"]  # none named: the default
    trials = [TrialConfig(env="star-mdp", strategy="sim-oprl", budget=40, seed=0),
              TrialConfig(env="star-mdp", strategy="sim-oprl", budget=40, seed=0, learner="tabular-dp"),
              TrialConfig(env="star-mdp", strategy="sim-oprl", budget=40, seed=0, learner="sb3-ppo")]
    assert plan(trials, 1, [folder]).trials["seconds"].tolist() == [10.0, 10.0, 500.0]


def test_committed_figures_that_name_no_learner_are_the_environments_default():
    figures = committed_figures()
    assert set(figures.loc[figures["env"] == "halfcheetah", "learner"]) == {"sb3-sac"}  # the paper run's
    estimate = plan([TrialConfig(env="halfcheetah", strategy="sim-oprl", dataset="random", budget=50, seed=0,
                                 learner="td3-bc")], 1, [])
    assert estimate.trials["source"].tolist() == ["unknown"]  # sb3-sac's times do not stand for td3-bc's


def test_the_committed_figures_cover_the_paper_suites_first_experiments():
    figures = committed_figures()
    for env in ("star-mdp", "gridworld", "sepsis", "minigrid-fourrooms"):
        assert {"references", "sim-oprl", "oprl-uniform"} <= set(figures.loc[figures["env"] == env, "strategy"])
    # a reused worker finishes a references trial within trials.csv's 0.1 s: 0.0 is a real figure
    assert figures["time_s"].notna().all() and (figures["time_s"] >= 0).all()
    assert (figures.loc[figures["strategy"] != "references", "time_s"] > 0).all()


def test_dry_run_prints_the_plan_and_runs_nothing(capsys, tmp_path: Path):
    output = tmp_path / "out"
    assert cli.main(["run", "--suite", "smoke", "--dry-run", "--workers", "2", "--output", str(output),
                     "--history", str(tmp_path / "none")]) == 0
    text = capsys.readouterr().out
    assert "suite smoke: 32 trials" in text and "| star-mdp | sim-oprl | 2 |" in text
    assert "estimated wall time with 2 workers" in text and "from committed figures" in text
    assert "| gridworld | sim-oprl/no-optimism | 2 | ? | 0 |" in text and "of unknown time" in text
    assert not output.exists()


def test_a_dry_run_of_a_resume_plans_only_the_trials_left(capsys, tmp_path: Path):
    from pbrl_bench.experiment.suite import expand, get_suite
    from pbrl_bench.run.runner import DONE, FINISHED

    output = tmp_path / "out"
    for trial in expand(get_suite("smoke"))[:5]:  # five trials finished, as an archive keeps them
        (output / FINISHED / trial.trial_id).mkdir(parents=True)
        (output / FINISHED / trial.trial_id / DONE).write_text("")
    args = ["run", "--suite", "smoke", "--dry-run", "--workers", "2", "--output", str(output),
            "--history", str(tmp_path / "none")]
    assert cli.main([*args, "--resume"]) == 0
    text = capsys.readouterr().out
    assert "32 trials into" in text and "5 of them finished there: the plan is of the other 27" in text
    assert "\n27 trials (" in text
    assert cli.main(args) == 0 and "\n32 trials (" in capsys.readouterr().out  # without --resume: all of them


def test_an_interrupted_piece_records_no_overhead():
    """Fitted to its finished trials alone, an interrupted piece's wall time (which holds the trials
    it stopped) would give an overhead of minutes a trial; it records none instead."""
    from types import SimpleNamespace

    import pandas as pd

    from pbrl_bench.run.cli import _overhead

    trials = [SimpleNamespace(trial_id=t) for t in ("a", "b", "c")]
    args = SimpleNamespace(address=None)
    done = pd.DataFrame({"trial_id": ["a", "b", "c"], "status": ["finished"] * 3, "time_s": [10.0, 10.0, 10.0]})
    assert _overhead(args, trials, {"a", "b", "c"}, SimpleNamespace(trials=done, wall_time_s=22.0), 2) == \
        pytest.approx(1.0, abs=0.02)  # three trials of 10 s on 2 workers: two rounds, 2·(10 + 1) = 22 s
    stopped = done.assign(status=["finished", "finished", "interrupted"], time_s=[10.0, 10.0, None])
    assert _overhead(args, trials, {"a", "b", "c"}, SimpleNamespace(trials=stopped, wall_time_s=300.0), 2) is None
