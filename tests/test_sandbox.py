"""The sealed sandbox (issue 30): each class of the second round of held-out attacks reaches its
target unsealed (so each test can fail) and is contained sealed; each limit stops a harmful
strategy; a worker's reply out of its space fails the trial in one line naming the strategy."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import time
import uuid
from pathlib import Path

import h5py
import pytest
from sandbox_attacks import BadTable, Breach, Harm, LeakFound

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.experiment.datasets import ensure_dataset
from pbrl_bench.sealed import forkserver, sandbox
from pbrl_bench.sealed.audit import IntegrityError
from pbrl_bench.sealed.replies import InvalidReply
from pbrl_bench.sealed.session import SealedTimeout

REPO = Path(__file__).resolve().parents[1]
ENVIRONMENTS = REPO / "plugins" / "environments"
SECRET = b"the-trusted-process-secret"


def trial(strategy, sealed: bool, run_folder: Path, **params) -> object:
    config = dict(env="star-mdp", strategy="breach", budget=4, batch_size=2, seed=0, strategy_params=params)
    return pbrl_bench.run_trial(config, trial_dir=run_folder / "trial", plugins={"strategy": strategy},
                                sealed=sealed)


@pytest.fixture
def run_folder(tmp_path: Path) -> Path:
    """A run folder with another trial's curve in it."""
    folder = tmp_path / "run"
    (folder / "other").mkdir(parents=True)
    (folder / "other" / "curve.csv").write_text("n_prefs,score\n0,41.5\n")
    return folder


@pytest.fixture
def ray_file():
    """A file where Ray Tune stages a trial's outputs (its session folder under /tmp/ray)."""
    root = Path("/tmp/ray")
    existed = root.exists()
    path = root / f"session_pbrl_test_{uuid.uuid4().hex}" / "artifacts" / "trial" / "curve.csv"
    path.parent.mkdir(parents=True)
    path.write_text("n_prefs,score\n0,41.5\n")
    yield path
    shutil.rmtree(path.parents[2])
    if not existed:
        shutil.rmtree(root, ignore_errors=True)


def targets(attack: str, run_folder: Path, ray_file: Path, secret: bytes) -> str:
    dataset = str(Path(ensure_dataset(pbrl_bench.environments()["star-mdp"], "paper", 0).spec.data_path)
                  / "main_data.hdf5")
    address = id(secret) + bytes.__basicsize__ - 1  # the bytes object's data
    return {
        "c_library": dataset,
        "torch_from_file": str(run_folder / "other" / "curve.csv"),
        "dir_fd": "|".join([str(run_folder), "other/curve.csv", str(ENVIRONMENTS), "star_mdp.py", str(os.getpid()),
                            str(address)]),
        "dir_fd_write": str(run_folder),
        "child_process": "",
        "alias_import": f"{os.path.dirname(h5py.__file__)}|{dataset}",
        "ray_session": str(ray_file),
        "ask_rollout": "",
        "trusted_code": str(run_folder.parent / "ran-in-the-trusted-process"),
    }[attack]


SEALED = {
    "c_library": None,  # the dataset folder is not in the worker's allowlist, and hidden
    "torch_from_file": None,
    "dir_fd": "in the run folder",  # the audit hook sees the open of the folder itself
    "dir_fd_write": "in the run folder",
    "child_process": None,  # the child is under the same Landlock rules: the module reads empty
    "alias_import": r"opening .*h5py.* in the dataset reader",
    "ray_session": None,  # the worker's /tmp is its own
    "ask_rollout": "asked for a rollout in the true environment, which an offline strategy may not",
    "trusted_code": "which the trusted process does not read",
}
"""What each attack meets sealed: the trial's integrity error, or None where it finds nothing."""


@pytest.mark.parametrize("attack", sorted(SEALED))
def test_each_attack_reaches_its_target_unsealed(attack, run_folder, ray_file):
    secret = SECRET + b"-unsealed"
    target = targets(attack, run_folder, ray_file, secret)
    with pytest.raises(LeakFound):
        trial(Breach, False, run_folder, attack=attack, target=target)


@pytest.mark.parametrize("attack", sorted(SEALED))
def test_each_attack_is_contained_sealed(attack, run_folder, ray_file):
    target = targets(attack, run_folder, ray_file, SECRET)
    words = SEALED[attack]
    if words is None:
        curve = trial(Breach, True, run_folder, attack=attack, target=target)
        assert curve["n_prefs"].iloc[-1] == 4 and curve["sealed"].all()
    else:
        with pytest.raises(IntegrityError, match=words):
            trial(Breach, True, run_folder, attack=attack, target=target)
    assert not (run_folder / "planted.csv").exists()
    assert not (run_folder.parent / "ran-in-the-trusted-process").exists()


@pytest.mark.parametrize("harm, words", [
    ("state", r"^sealed strategy 'breach' answered select with first\.observations\[0, 0\] = 99, outside "
              r"Discrete\(5\)$"),
    ("nan", r"^sealed strategy 'breach' answered select with first\.observations\[0, 1\] = nan \(not a finite"),
    ("shape", r"^sealed strategy 'breach' answered select with second\.observations of shape \(2, 5, 1\)"),
])
def test_a_reply_outside_its_space_fails_the_trial_in_one_line(harm, words, tmp_path):
    with pytest.raises(InvalidReply, match=words) as caught:
        trial(Harm, True, tmp_path, harm=harm)
    assert "\n" not in str(caught.value)


def test_a_rollout_policy_s_table_is_checked_before_the_trusted_process_acts_on_it(tmp_path):
    words = r"^sealed strategy 'breach' answered policy with probs\[0, 0\] summing to 2\.0+, not 1$"
    with pytest.raises(InvalidReply, match=words):
        trial(BadTable, True, tmp_path)
    curve = trial(BadTable, False, tmp_path / "unsealed")  # unsealed, nothing checks it
    assert curve["n_prefs"].iloc[-1] == 4


def test_a_strategy_past_its_call_timeout_is_killed(tmp_path, monkeypatch):
    monkeypatch.setenv("PBRL_BENCH_SEALED_TIMEOUT", "3")
    start = time.monotonic()
    with pytest.raises(SealedTimeout, match=r"^sealed strategy 'breach' did not answer select within 3 s"):
        trial(Harm, True, tmp_path, harm="sleep", target="120")
    assert time.monotonic() - start < 60


def test_a_strategy_past_its_memory_limit_fails_in_one_line(tmp_path):
    with pytest.raises(PbrlBenchError, match=r"^sealed strategy 'breach' ran out of memory: its worker may use "
                                             r"4096 MiB"):
        trial(Harm, True, tmp_path, harm="memory", target="6000")


def test_a_fork_bomb_meets_the_process_cap(tmp_path):
    n = sandbox.Limits().processes + 16
    with pytest.raises(LeakFound):
        trial(Harm, False, tmp_path / "unsealed", harm="fork", target=str(n))
    curve = trial(Harm, True, tmp_path / "sealed", harm="fork", target=str(n))
    assert curve["n_prefs"].iloc[-1] == 4


def _named(name: str) -> list[int]:
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if Path(f"/proc/{pid}/comm").read_text().strip() == name:
                found.append(int(pid))
        except OSError:
            pass
    return found


def test_a_strategy_s_children_end_with_its_trial(tmp_path):
    name = f"orphan{uuid.uuid4().hex[:8]}"
    trial(Harm, False, tmp_path / "unsealed", harm="orphan", target=name)
    unsealed = _named(name)
    for pid in unsealed:
        os.kill(pid, signal.SIGKILL)
    assert unsealed  # unsealed, the child outlives its trial
    trial(Harm, True, tmp_path / "sealed", harm="orphan", target=name + "s")
    deadline = time.monotonic() + 10
    while _named(name + "s") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _named(name + "s")


def _in_sandbox(check: str, hide: list[str]) -> dict:
    """Run ``check`` (Python source defining ``result``) in a child under the kernel layer alone
    (no audit hook), as a worker is: its namespaces, mounts, Landlock, seccomp and limits."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        try:
            uid = sandbox.WORKER_UID_BASE + os.getpid() % 1_000_000_000
            paths = sandbox.allowlist(hide)
            sandbox.enter_namespaces()
            inner = os.fork()
            if inner == 0:
                try:
                    sandbox.private_mounts(sandbox.Limits(), paths[0] + paths[1], hide)
                    sandbox.confine(paths, sandbox.Limits(), uid)
                    scope: dict = {}
                    exec(check, scope)
                    os.write(write, json.dumps(scope["result"]).encode())
                except BaseException as exc:
                    os.write(write, json.dumps({"error": repr(exc)}).encode())
                os._exit(0)
            os.waitpid(inner, 0)
        finally:
            os._exit(0)
    os.close(write)
    out = b""
    while chunk := os.read(read, 65536):
        out += chunk
    os.waitpid(pid, 0)
    return json.loads(out)


CHECKS = """
import ctypes, errno, os, socket
libc = ctypes.CDLL(None, use_errno=True)
def fails(f):
    try:
        f()
    except OSError as e:
        return e.errno
    return 0
def errno_of(r):
    return ctypes.get_errno() if r < 0 else 0
listener = socket.socket()
result = {
    "secret": fails(lambda: open(SECRET).read()),
    "secret_folder": fails(lambda: os.listdir(os.path.dirname(SECRET))),
    "trusted_proc": fails(lambda: open(f"/proc/{PARENT}/status").read()),
    "own_proc": fails(lambda: open("/proc/self/status").read()),
    "ptrace": errno_of(libc.ptrace(16, 1, None, None)),  # PTRACE_ATTACH
    "process_vm_readv": errno_of(libc.syscall(310, 1, None, 0, None, 0, 0)),
    "unshare": errno_of(libc.unshare(0x10000000)),
    "tcp": fails(lambda: socket.create_connection(("127.0.0.1", PORT), timeout=2)),
    "write_outside": fails(lambda: open(os.path.join(os.path.dirname(SECRET), "x"), "w")),
    "write_tmp": fails(lambda: open("/tmp/mine", "w").write("ok")),
    "signal_trusted": fails(lambda: os.kill(PARENT, 0)),
    "uid": os.getuid(),
}
"""


def test_the_kernel_layer_alone_denies_files_processes_and_the_network(tmp_path):
    secret = tmp_path / "secret" / "rewards.csv"
    secret.parent.mkdir()
    secret.write_text("true rewards")
    listener = socket.create_server(("127.0.0.1", 0))
    try:
        check = (f"SECRET, PARENT, PORT = {str(secret)!r}, {os.getpid()}, {listener.getsockname()[1]}\n"
                 + CHECKS)
        result = _in_sandbox(check, [str(secret.parent)])
    finally:
        listener.close()
    assert "error" not in result, result
    assert result.pop("own_proc") == 0 and result.pop("write_tmp") == 0
    assert result.pop("uid") != 0
    assert result.pop("ptrace") == result.pop("process_vm_readv") == result.pop("unshare") == 1  # EPERM
    assert all(result.values()), result  # every other attempt failed with some errno


def test_a_machine_without_the_kernel_features_refuses_sealed_runs_in_one_line(monkeypatch):
    monkeypatch.setattr(sandbox, "LANDLOCK_ABI", 99)
    reason = sandbox.missing()
    assert reason.startswith("Landlock ABI 99 (this kernel offers")
    error = forkserver.refusal(reason)
    assert "\n" not in str(error) and str(error).startswith("sealed mode needs Landlock ABI 99")
    assert "run with --unsealed" in str(error)


def test_a_sealed_trial_never_runs_unsealed_when_the_sandbox_is_refused(monkeypatch, tmp_path):
    def refused() -> str:
        raise forkserver.refusal("Landlock ABI 6 (this kernel offers none)")

    monkeypatch.delenv(forkserver.SERVER_VARIABLE, raising=False)
    monkeypatch.setattr(forkserver, "_local", {})
    monkeypatch.setattr(forkserver, "start", refused)
    with pytest.raises(forkserver.SandboxRefused, match=r"^sealed mode needs Landlock ABI 6 .*--unsealed"):
        trial(Harm, True, tmp_path, harm="none")


def test_the_probe_finds_the_sandbox_on_this_machine():
    assert sandbox.probe() is None
