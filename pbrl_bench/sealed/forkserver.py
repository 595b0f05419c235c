"""A clean process that forks sealed workers.

It is started from a fresh interpreter (no environment module, no dataset path in its
environment), imports the heavy libraries once, and forks one worker per trial on request over a
Unix socket: a trial pays a fork, not an interpreter start. ``run`` starts one server for all its
trials (``SERVER_VARIABLE`` names its socket); a process that finds none starts its own.
"""

from __future__ import annotations

import atexit
import importlib
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from multiprocessing.connection import Connection

from pbrl_bench.api.errors import PbrlBenchError

SERVER_VARIABLE = "PBRL_BENCH_SEALED_SERVER"
"""The socket of a running server, inherited by the trial processes of a run."""
PRELOAD = ("numpy", "torch", "gymnasium", "pbrl_bench.sealed.worker")
HIDDEN_PREFIXES = ("PBRL_BENCH", "MINARI", "RAY_", "TUNE_")
"""Environment variables a server (and so every worker) starts without."""
_local: dict[str, str] = {}


def address() -> str:
    """The socket of a server this process may use: its run's (``SERVER_VARIABLE``, when on this
    machine), else its own, started on first use."""
    path = os.environ.get(SERVER_VARIABLE, "")
    return path if os.path.exists(path) else _local.get("path") or start()


def connect() -> Connection:
    """A connection to a fresh sealed worker."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.connect(address())
    return Connection(sock.detach())


def start() -> str:
    """Start a server for this process (it ends when this process does); returns its socket."""
    folder = tempfile.mkdtemp(prefix="pbrl-bench-sealed-")
    path = os.path.join(folder, "server.sock")
    env = {k: v for k, v in os.environ.items() if not k.startswith(HIDDEN_PREFIXES)}
    server = subprocess.Popen([sys.executable, "-m", "pbrl_bench.sealed.forkserver", path], cwd=folder, env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert server.stdout is not None
    if server.stdout.readline() != b"ready\n":
        raise PbrlBenchError("the sealed-worker server did not start (its error is on stderr above)")

    def stop() -> None:
        server.stdin.close()  # type: ignore[union-attr]
        server.wait()
        shutil.rmtree(folder, ignore_errors=True)

    atexit.register(stop)
    _local["path"] = path
    return path


def _serve(path: str) -> None:
    """The server's loop: fork a worker per connection until stdin (its parent) closes."""
    for module in PRELOAD:
        importlib.import_module(module)
    from pbrl_bench.sealed import worker

    worker.warm_up()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(64)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # workers are reaped by the kernel
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # what workers print goes where the trial's stderr goes
    while True:
        ready, _, _ = select.select([listener, sys.stdin], [], [])
        if sys.stdin in ready and not os.read(sys.stdin.fileno(), 1024):
            return
        if listener in ready:
            conn, _ = listener.accept()
            if os.fork() == 0:
                listener.close()
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                os.close(sys.stdin.fileno())
                try:
                    worker.serve(Connection(conn.detach()))
                finally:
                    os._exit(0)
            conn.close()


if __name__ == "__main__":
    _serve(sys.argv[1])
