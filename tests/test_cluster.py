"""A real two-node Ray cluster on this machine (a head and a second node, separate raylets as on
two machines): ``run --address`` gives the curves of a local run, and killing the second node
mid-run loses nothing (its trials are rerun on the head).

The nodes are started by Ray's own ``ray.cluster_utils.Cluster`` (what ``ray start --head`` and
``ray start --address`` start, one raylet per node) in a helper process, so that the test stops
exactly the processes it started and never another Ray on the machine.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.heavy

ARGS = ["run", "--suite", "smoke", "--env", "star-mdp", "--seeds", "2", "--budget", "8",
        "--strategy", "oprl-uniform", "--strategy", "sim-oprl"]
N_TRIALS = 2 * 3
SAME = ["env", "dataset", "strategy", "seed", "n_prefs", "score", "value", "trial_id"]
NODES = """
import sys
from ray.cluster_utils import Cluster
cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
second = cluster.add_node(num_cpus=1)
cluster.wait_for_nodes()
print(cluster.address, flush=True)
sys.stdin.readline()                      # "kill": the second node dies as a machine would
cluster.remove_node(second, allow_graceful=False)
print("killed", flush=True)
sys.stdin.readline()                      # end of test
cluster.shutdown()
"""


@pytest.fixture
def cluster():
    nodes = subprocess.Popen([sys.executable, "-c", NODES], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True)
    address = nodes.stdout.readline().strip()
    assert address, "the cluster did not start"

    def kill_second_node() -> None:
        nodes.stdin.write("kill\n")
        nodes.stdin.flush()
        assert nodes.stdout.readline().strip() == "killed"

    try:
        yield address, kill_second_node
    finally:
        nodes.communicate("end\n", timeout=120)


def _curves(folder: Path) -> pd.DataFrame:
    return pd.read_csv(folder / "curves.csv")[SAME].sort_values(["trial_id", "n_prefs"]).reset_index(drop=True)


def test_a_two_node_cluster_with_a_node_killed_gives_the_local_curves(cluster, run_cli, tmp_path):
    address, kill_second_node = cluster
    local = run_cli(*ARGS, "--workers", "2", "--output", tmp_path / "local", timeout=1200)
    assert local.returncode == 0, local.stderr[-3000:]

    out = tmp_path / "cluster"
    command = [sys.executable, "-m", "pbrl_bench", *ARGS, "--address", address, "--output", str(out)]
    driver = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while not list((out / "finished").glob("*/DONE")) and driver.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    kill_second_node()
    _, stderr = driver.communicate(timeout=1200)
    assert driver.returncode == 0, stderr[-3000:]
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == N_TRIALS and (trials["status"] == "finished").all()
    pd.testing.assert_frame_equal(_curves(out), _curves(tmp_path / "local"))
