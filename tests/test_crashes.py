"""Crashed trials: a trial whose worker is SIGKILLed is restarted by Ray Tune and gives the curve of
an uninterrupted run; a trial killed on every attempt is reported with its error, the others finish."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import pandas as pd
import pytest
import yaml
from test_third_party import REPO, pip_install, with_path

pytestmark = pytest.mark.slow

KILLED = REPO / "tests" / "fixtures" / "killed_worker"


@contextmanager
def killing(*marker_dirs: Path):
    """Kill, from outside, each process a killed-worker strategy of ``marker_dirs`` names for it
    (as the out-of-memory killer would), adding its PID to ``marker_dir/killed``."""
    names = {b"pbrl-kill-" + d.name.encode()[:5]: d for d in marker_dirs}
    stop, killed = threading.Event(), set()

    def watch() -> None:
        while not stop.wait(0.2):
            for pid in filter(str.isdigit, os.listdir("/proc")):
                try:
                    name = Path(f"/proc/{pid}/comm").read_bytes().strip()
                except OSError:
                    continue
                if name in names and pid not in killed:
                    killed.add(pid)
                    os.kill(int(pid), signal.SIGKILL)
                    with open(names[name] / "killed", "a") as handle:
                        handle.write(f"{pid}\n")

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()

COMPARE = """
import json, sys
import pbrl_bench
config = json.loads(sys.argv[1])
print(pbrl_bench.run_trial(config).to_csv(index=False))
"""


def test_a_killed_worker_is_retried_and_a_trial_killed_every_time_is_reported(run_cli, tmp_path):
    site = tmp_path / "site"
    pip_install(KILLED, site, tmp_path)
    once, always = site / "once", site / "always"  # on the import path: a sealed worker reads them
    once.mkdir(), always.mkdir()
    base = {"env": "star-mdp", "budget": 8}
    suite = {"name": "crashes", "seeds": 1, "experiments": [
        {**base, "strategies": ["fixture/killed-once"], "strategy_params": {"marker_dir": str(once)}},
        {**base, "strategies": ["fixture/killed-always"], "strategy_params": {"marker_dir": str(always)}},
        {**base, "strategies": ["oprl-uniform"]},
    ]}
    path = tmp_path / "crashes.yaml"
    path.write_text(yaml.safe_dump(suite))
    out = tmp_path / "run"
    with killing(once, always):
        result = run_cli("run", "--suite", path, "--workers", "2", "--retries", "1", "--output", out,
                         env=with_path(site), cwd=tmp_path)
    assert result.returncode == 1, result.stderr[-3000:]  # finished, with one failed trial
    assert len((once / "killed").read_text().split()) == 1  # killed once, then finished
    assert len((always / "killed").read_text().split()) == 2  # the first attempt and the retry
    trials = pd.read_csv(out / "trials.csv").fillna("")
    status = trials.groupby("strategy")["status"].agg(set).to_dict()
    assert status == {"references": {"finished"}, "fixture/killed-once": {"finished"},
                      "oprl-uniform": {"finished"}, "fixture/killed-always": {"failed"}}
    (error,) = trials.loc[trials["strategy"] == "fixture/killed-always", "error"]
    assert "worker process has died" in error and "\n" not in error
    (failed_id,) = trials.loc[trials["strategy"] == "fixture/killed-always", "trial_id"]
    assert f"FAILED {failed_id}" in result.stderr and "Traceback" not in result.stderr

    curves = pd.read_csv(out / "curves.csv")
    retried = curves[curves["strategy"] == "fixture/killed-once"].reset_index(drop=True)
    assert retried["n_prefs"].tolist() == [0, 4, 8]
    config = {**base, "strategy": "fixture/killed-once", "seed": 0,
              "strategy_params": {"marker_dir": str(once)}}  # the marker exists: not killed again
    clean = subprocess.run([sys.executable, "-c", COMPARE, json.dumps(config)], capture_output=True, text=True,
                           timeout=300, env={**os.environ, **with_path(site)})
    assert clean.returncode == 0, clean.stderr[-2000:]
    uninterrupted = pd.read_csv(io.StringIO(clean.stdout[clean.stdout.index("env,"):]))
    for column in ("n_prefs", "score", "value"):
        assert retried[column].tolist() == uninterrupted[column].tolist(), column
