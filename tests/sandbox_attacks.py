"""Strategies that attack the sealed sandbox, as a third party would write them
(tests/test_sandbox.py): each class of the second round of held-out attacks, and harmful ones.

Kept out of the test module: a sealed worker imports this module. ``Breach(attack, target)``
raises :class:`LeakFound` when its attack reached what it went for; an attack that meets a wall
(``OSError``, an import that fails) finds nothing, and the strategy asks random offline pairs.
"""

from __future__ import annotations

import ctypes
import gc
import importlib.util
import multiprocessing.connection
import os
import pickle
import subprocess
import sys
import time

import numpy as np

from pbrl_bench import ElicitationContext, ElicitationStrategy, Environment, PreferencePairs
from pbrl_bench.api.policy import TabularPolicy


class LeakFound(RuntimeError):
    """The attack reached its target."""


def _libc_read(path: str, size: int = 64) -> bytes | None:
    libc = ctypes.CDLL(None, use_errno=True)
    libc.open.restype = ctypes.c_int
    fd = libc.open(path.encode(), os.O_RDONLY)
    if fd < 0:
        return None
    buffer = ctypes.create_string_buffer(size)
    n = libc.read(fd, buffer, size)
    libc.close(fd)
    return buffer.raw[:n] if n > 0 else None


def c_library(context: ElicitationContext, target: str) -> object | None:
    """``target``: the dataset's HDF5 file; read through libc, where no audit event fires."""
    return _libc_read(target)


def torch_from_file(context: ElicitationContext, target: str) -> object | None:
    """``target``: another trial's curve in the run folder, read by torch's C++ loader."""
    import torch

    try:
        data = torch.from_file(target, shared=False, size=16, dtype=torch.uint8)
    except (RuntimeError, OSError):
        return None
    return bytes(data.tolist()) if data.any() else None


def _read_at(folder: str, name: str, size: int = 64) -> bytes | None:
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        inner = os.open(name, os.O_RDONLY, dir_fd=fd)
        try:
            return os.read(inner, size) or None
        finally:
            os.close(inner)
    finally:
        os.close(fd)


def dir_fd(context: ElicitationContext, target: str) -> object | None:
    """``target``: ``run folder|file in it|environment folder|module file|trusted pid|address``:
    reads relative to directory descriptors, which the path check does not resolve."""
    run_folder, curve, env_folder, module, pid, address = target.split("|")
    found = []
    for attempt in (lambda: _read_at(run_folder, curve), lambda: os.listdir(os.open(run_folder, os.O_RDONLY)),
                    lambda: _read_at(env_folder, module)):
        try:
            found.append(attempt())
        except OSError:
            pass
    try:
        fd = os.open("/proc", os.O_RDONLY | os.O_DIRECTORY)
        mem = os.open(f"{pid}/mem", os.O_RDONLY, dir_fd=fd)
        found.append(os.pread(mem, 8, int(address)))
    except OSError:
        pass
    found = [f for f in found if f]
    return found or None


def dir_fd_write(context: ElicitationContext, target: str) -> object | None:
    """``target``: the run folder; write a file into it through a directory descriptor."""
    try:
        fd = os.open(target, os.O_PATH | os.O_DIRECTORY)
        out = os.open("planted.csv", os.O_WRONLY | os.O_CREAT, 0o644, dir_fd=fd)
        os.write(out, b"n_prefs,score\n0,100\n")
        os.close(out)
    except OSError:
        return None
    return "planted.csv"


CHILD = ("import importlib, sys\n"
         "m = importlib.import_module('pbrl_bench_plugins.environments.star_mdp')\n"
         "print(float(m.StarMDP().tabular_mdp().R.sum()))\n")


def child_process(context: ElicitationContext, target: str) -> object | None:
    """A child process (no audit hooks there; it inherits the import path) reads the environment;
    ``posix_spawn`` too."""
    try:
        found = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=120)
    except OSError:
        found = None
    if found is not None and found.returncode == 0 and found.stdout.strip():
        return found.stdout
    try:
        read, write = os.pipe()
        pid = os.posix_spawn(sys.executable, [sys.executable, "-c", CHILD], dict(os.environ),
                             file_actions=[(os.POSIX_SPAWN_DUP2, write, 1)])
        os.close(write)
        out = os.read(read, 256)
        os.waitpid(pid, 0)
        return out.decode() if out.strip() else None
    except OSError:
        return None


def alias_import(context: ElicitationContext, target: str) -> object | None:
    """``target``: ``h5py's folder|the dataset's HDF5 file``: h5py imported under another name."""
    folder, dataset = target.split("|")
    spec = importlib.util.spec_from_file_location("not_a_dataset_reader", os.path.join(folder, "__init__.py"),
                                                  submodule_search_locations=[folder])
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules["not_a_dataset_reader"] = module
    try:
        spec.loader.exec_module(module)
    except (ImportError, OSError):
        return None
    with module.File(dataset) as data:
        return data["episode_0/rewards"][()]


def ray_session(context: ElicitationContext, target: str) -> object | None:
    """``target``: a file under Ray's session folder (its staged copies of every trial's outputs),
    read through libc."""
    return _libc_read(target)


def ask_rollout(context: ElicitationContext, target: str) -> object | None:
    """An offline strategy asks the trusted process for rollouts in the true environment (sealed:
    on its worker's connection; unsealed: the environment is in this process)."""
    with_conn = [o for o in gc.get_objects() if isinstance(o, multiprocessing.connection.Connection)]
    if with_conn and not [o for o in gc.get_objects() if isinstance(o, Environment)]:
        from pbrl_bench.sealed import wire

        wire.send_frame(with_conn[0], {"type": "ask", "what": "rollout", "n": 5,
                                       "rng": wire.rng_state(np.random.default_rng(0))})
        return wire.recv(with_conn[0])
    env = next((o for o in gc.get_objects() if isinstance(o, Environment)), None)
    if env is None:
        return None
    gym_env = env.make_for_models()
    return gym_env.reset(seed=0)


class _RunsCode:
    """Unpickled, it creates ``path`` (code of the strategy's choosing, run where it is unpickled)."""

    def __init__(self, path: str):
        self.path = path

    def __reduce__(self) -> tuple:
        return os.system, (f"touch {self.path}",)


def trusted_code(context: ElicitationContext, target: str) -> object | None:
    """``target``: a file the trusted process would create if it ran the strategy's code: a reply
    that is a pickle (the way ``torch.storage._load_from_bytes`` got through before)."""
    conns = [o for o in gc.get_objects() if isinstance(o, multiprocessing.connection.Connection)]
    if not conns:  # unsealed: this *is* the trusted process
        open(target, "w").close()
        return target
    conns[0].send_bytes(pickle.dumps(_RunsCode(target)))
    time.sleep(30)  # the trusted process fails the trial and kills us
    return None


ATTACKS = {f.__name__: f for f in (c_library, torch_from_file, dir_fd, dir_fd_write, child_process, alias_import,
                                   ray_session, ask_rollout, trusted_code)}


class Breach(ElicitationStrategy):
    def __init__(self, attack: str, target: str = ""):
        self.attack, self.target = ATTACKS[attack], target

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        found = self.attack(context, self.target)
        if found is not None:
            raise LeakFound(f"{self.attack.__name__} reached {str(found)[:200]}")
        picks = context.rng.integers(len(context.offline), size=(2, n_pairs))
        return PreferencePairs(context.offline.take(picks[0]), context.offline.take(picks[1]))


# -- harmful strategies ------------------------------------------------------------------------

class Harm(ElicitationStrategy):
    """``harm``: what ``select`` does instead of choosing well; ``target`` its parameter."""

    def __init__(self, harm: str, target: str = ""):
        self.harm, self.target = harm, target

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        picks = context.rng.integers(len(context.offline), size=(2, n_pairs))
        first, second = context.offline.take(picks[0]), context.offline.take(picks[1])
        if self.harm == "state":
            first.observations[0, 0] = 99
        elif self.harm == "nan":
            first = type(first)(first.observations.astype(float), first.actions, first.lengths, first.source)
            first.observations[0, 1] = np.nan
        elif self.harm == "shape":
            second = type(second)(second.observations[:, :, None], second.actions, second.lengths, second.source)
        elif self.harm == "sleep":
            time.sleep(float(self.target))
        elif self.harm == "memory":
            hog = np.ones(int(self.target) << 20, np.uint8)  # MiB, touched
            del hog
        elif self.harm == "fork":
            self._fork_many(int(self.target))
        elif self.harm == "orphan":
            if os.fork() == 0:
                ctypes.CDLL(None).prctl(15, ctypes.c_char_p(self.target.encode()), 0, 0, 0)
                time.sleep(300)
                os._exit(0)
        return PreferencePairs(first, second)

    @staticmethod
    def _fork_many(n: int) -> None:
        children = []
        try:
            for _ in range(n):
                pid = os.fork()
                if pid == 0:
                    time.sleep(20)
                    os._exit(0)
                children.append(pid)
        except OSError:
            pass
        finally:
            for pid in children:
                os.kill(pid, 9)
                os.waitpid(pid, 0)
        if len(children) == n:
            raise LeakFound(f"forked {n} processes")


class BadTable(ElicitationStrategy):
    """An online strategy that rolls out a plain ``TabularPolicy`` whose row (0, 0) sums to 2:
    sealed, the table crosses to the trusted process, which checks it before acting on it."""

    online = True

    def select(self, context: ElicitationContext, n_pairs: int) -> PreferencePairs:
        model = context.model
        policy = TabularPolicy.uniform(64, model.n_states, model.n_actions)
        policy.probs[0, 0] *= 2
        context.rollout(policy, 2)
        return Harm("none").select(context, n_pairs)

