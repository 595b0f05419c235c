"""A real two-node Ray cluster on this machine: a head started with ``ray start --head`` and a
second node with ``ray start --address`` (separate raylets, as on two machines). ``run --address``
gives the curves of a local run, and killing the second node mid-run, its trial on it included,
loses nothing: that trial is rerun on the head.

Each node is a ``ray start --block`` process in a session of its own with a temporary directory
of its own, so the test stops exactly the processes it started, never another Ray on the machine.

Datasets and model fits are not shared with the second node: it runs in a mount namespace of its
own (``unshare``, so as root) with an empty tmpfs over the cluster run's data directory, as a
machine without shared storage sees that path. Its trials build their datasets and fits from the
seeds, and the test requires one of them to finish there before the node is killed: the curves
are still the local run's.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.heavy

RAY = Path(sys.executable).with_name("ray")
PRIVATE_DATA = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
                'mount -t tmpfs -o size=512m tmpfs "$0" && exec "$@"']
"""Prefix of a command that runs with an empty tmpfs over the folder given next."""
ARGS = ["run", "--suite", "smoke", "--env", "star-mdp", "--seeds", "2", "--budget", "40",
        "--strategy", "oprl-uniform", "--strategy", "sim-oprl"]
"""Budget 40: a trial takes about 2 s in a reused worker (budget 8 took well under one, and the
run ended before the second node was seen between two trials)."""
N_TRIALS = 2 * 3
SAME = ["env", "dataset", "strategy", "seed", "n_prefs", "score", "value", "trial_id"]
NODE = ["--block", "--num-cpus", "1", "--num-gpus", "0", "--object-store-memory", str(200 * 2**20),
        "--node-ip-address", "127.0.0.1", "--disable-usage-stats"]
TWO_NODES = """
import sys, time
import ray
ray.init(address=sys.argv[1], logging_level="ERROR")
while sum(node["Alive"] for node in ray.nodes()) < 2:
    time.sleep(0.5)
"""


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _tree(pid: int) -> list[int]:
    """``pid`` and every process below it (from ``/proc``)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        found.append(todo.pop())
        todo += children.get(found[-1], [])
    return found


def _trial_workers(pid: int, running: bool = False) -> set[int]:
    """Ray Tune trial workers below ``pid`` (only those running a trial's ``train`` if ``running``)."""
    found = set()
    for child in _tree(pid):
        try:
            title = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if title.startswith(b"ray::ImplicitFunc.train" if running else b"ray::ImplicitFunc"):
            found.add(child)
    return found


def _finished_by(out: Path, workers: set[int]) -> set[str]:
    """Finished trials of run folder ``out`` whose results came from one of ``workers``."""
    found = set()
    for done in (out / "finished").glob("*/DONE"):
        results = out / "tune" / done.parent.name / "result.json"
        for line in results.read_text().splitlines() if results.exists() else []:
            try:
                if json.loads(line)["pid"] in workers:
                    found.add(done.parent.name)
            except (ValueError, KeyError):  # a line still being written
                continue
    return found


def _kill(pid: int) -> None:
    """SIGKILL ``pid`` and everything below it at once, as when a machine dies."""
    for victim in _tree(pid):
        try:
            os.kill(victim, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.fixture
def cluster(tmp_path):
    if not RAY.exists():
        pytest.skip(f"no ray command beside {sys.executable}")
    if os.geteuid() != 0 or not shutil.which("unshare"):
        pytest.skip("the second node's own data directory needs root and unshare")
    data = tmp_path / "cluster-data"
    data.mkdir()
    port, nodes = _free_port(), []
    address = f"127.0.0.1:{port}"
    temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes

    def start(*args: str, prefix: tuple[str, ...] = ()) -> subprocess.Popen:
        command = [*prefix, str(RAY), "start", *args, *NODE, "--temp-dir", temp]
        nodes.append(subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        return nodes[-1]

    try:
        start("--head", "--port", str(port), "--include-dashboard", "false")
        second = start("--address", address, prefix=(*PRIVATE_DATA, str(data)))
        subprocess.run([sys.executable, "-c", TWO_NODES, address], check=True, timeout=180)
        yield address, second, data
    finally:
        for node in reversed(nodes):
            if node.poll() is None:
                node.send_signal(signal.SIGTERM)  # ray start --block stops its node's processes
                try:
                    node.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    _kill(node.pid)
        shutil.rmtree(temp, ignore_errors=True)


def _curves(folder: Path) -> pd.DataFrame:
    return pd.read_csv(folder / "curves.csv")[SAME].sort_values(["trial_id", "n_prefs"]).reset_index(drop=True)


def test_a_two_node_cluster_with_a_node_killed_gives_the_local_curves(cluster, run_cli, tmp_path):
    address, second, data = cluster
    local = run_cli(*ARGS, "--workers", "2", "--output", tmp_path / "local", timeout=1200)
    assert local.returncode == 0, local.stderr[-3000:]

    out = tmp_path / "cluster"
    command = [sys.executable, "-m", "pbrl_bench", *ARGS, "--address", address, "--output", str(out)]
    driver = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PBRL_BENCH_DATA": str(data)})
    workers: set[int] = set()  # the second node's trial workers seen so far
    deadline = time.monotonic() + 900
    while time.monotonic() < deadline and driver.poll() is None:
        workers |= _trial_workers(second.pid)
        if _finished_by(out, workers) and _trial_workers(second.pid, running=True):
            break
        time.sleep(0.1)
    _kill(second.pid)  # at once, mid-trial: it runs one
    assert driver.poll() is None and _finished_by(out, workers), \
        "the second node finished no trial, or ran none after it"
    _, stderr = driver.communicate(timeout=1200)
    assert driver.returncode == 0, stderr[-3000:]
    assert "Traceback" not in stderr
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == N_TRIALS and (trials["status"] == "finished").all()
    pd.testing.assert_frame_equal(_curves(out), _curves(tmp_path / "local"))
