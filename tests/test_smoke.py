"""End to end: the whole ``smoke`` suite through Ray Tune, then ``pbrl-bench leaderboard``."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from pbrl_bench.api.references import REFERENCE_ROWS
from pbrl_bench.experiment.suite import expand, get_suite

pytestmark = pytest.mark.slow

REQUIRED = ["env", "dataset", "strategy", "labeller", "learner", "seed", "n_prefs", "score"]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory, run_cli_module):
    out = tmp_path_factory.mktemp("smoke") / "run"
    result = run_cli_module("run", "--suite", "smoke", "--output", out,
                            env={"RAY_USAGE_STATS_ENABLED": "0"}, cwd=out.parent)
    return out, result


def test_smoke_suite_completes_with_every_curve(smoke_run):
    out, result = smoke_run
    assert result.returncode == 0, result.stderr[-3000:]
    trials = expand(get_suite("smoke"))
    status = pd.read_csv(out / "trials.csv")
    assert len(status) == len(trials) and (status["status"] == "finished").all()
    curves = pd.read_csv(out / "curves.csv")
    assert set(REQUIRED) <= set(curves.columns)
    assert curves["score"].notna().all()
    expected = {(t.env, t.strategy, t.seed) for t in trials if t.kind == "elicitation"}
    expected |= {(t.env, ref, t.seed) for t in trials if t.kind == "references"
                 for ref in REFERENCE_ROWS}
    assert set(curves[["env", "strategy", "seed"]].itertuples(index=False, name=None)) == expected
    for trial in trials:
        if trial.kind == "elicitation":
            rows = curves[(curves["env"] == trial.env) & (curves["strategy"] == trial.strategy)
                          & (curves["seed"] == trial.seed)]
            assert rows["n_prefs"].iloc[0] == 0 and rows["n_prefs"].max() == trial.budget
    refs = curves[curves["strategy"] == "pi-star"]
    assert (refs["score"] - 100).abs().max() < 1e-6
    # stdout is a pipe here, not a terminal: one line per ended trial instead of the live bar
    lines = [line for line in result.stdout.splitlines() if line.startswith("[") and " finished " in line]
    assert len(lines) == len(trials) and lines[-1].startswith(f"[{len(trials)}/{len(trials)}] finished ")
    ids = {trial.trial_id for trial in trials}
    for line in lines:  # one whole line each, however long the id (a log is not wrapped at 80 columns)
        match = re.fullmatch(r"\[\d+/\d+\] finished (\S+) \(0 failed, ETA (\?|\d+ s)\)", line)
        assert match is not None and match.group(1) in ids, line


def test_leaderboard_names_every_strategy_and_is_reprinted(smoke_run, run_cli_module):
    out, _ = smoke_run
    board = (out / "leaderboard.md").read_text()
    for trial in expand(get_suite("smoke")):
        if trial.kind == "elicitation":
            assert f"| {trial.strategy} " in board, trial.strategy
    for ref in REFERENCE_ROWS:
        assert f"| *{ref}* (reference) " in board, ref
    assert "pbop *(online)*" in board
    for env in ("star-mdp", "gridworld"):
        assert f"## {env}" in board
    again = run_cli_module("leaderboard", out)
    assert again.returncode == 0, again.stderr
    assert again.stdout.strip() == board.strip()
