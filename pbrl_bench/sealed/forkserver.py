"""A clean process that forks sealed workers.

It is started from a fresh interpreter (no environment module, no dataset path in its
environment), imports the heavy libraries once, tries the sandbox once (``sandbox.probe``: a
machine that lacks a feature gets a server that refuses, in one line naming it), and forks one
worker per trial on request over a Unix socket: a trial pays a fork, not an interpreter start.
``run`` starts one server for all its trials (``SERVER_VARIABLE`` names its socket); a process
that finds none starts its own.

A trial's connection: the trusted process sends ``("start", seal, sys.path, limits)``; the
server's child unshares the worker's namespaces and forks the worker (PID 1 there), which enters
the rest of its sandbox and serves the trial; the child sends the trusted process a pidfd of the
worker (one byte ``p`` with the descriptor attached; ``e`` and an error frame when the sandbox
could not start), by which the trusted process kills it (and with it everything it forked) on a
timeout and when the trial ends.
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
from typing import Any

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.sealed import sandbox, wire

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


REFUSAL = "unavailable "
"""How a server that cannot sandbox its workers starts its first line."""


class SandboxRefused(PbrlBenchError):
    """This machine lacks a feature the sealed sandbox needs (the message names it)."""


def refusal(feature: str) -> SandboxRefused:
    return SandboxRefused(f"sealed mode needs {feature}, which this machine lacks; run with --unsealed to run "
                          "strategies without the sandbox (docs/architecture.md, 'Sealed mode')")


def connect(seal: Any, path: list[str], limits: sandbox.Limits) -> tuple[Connection, int]:
    """A connection to a fresh sealed worker, sandboxed under ``seal`` and ``limits``, and a
    pidfd of it."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.connect(address())
    sock.sendall(b"s")  # the server's child reads the start message whole, below
    conn = Connection(os.dup(sock.fileno()))
    wire.send(conn, ("start", seal, path, limits))
    message, fds, _, _ = socket.recv_fds(sock, 1, 1)
    sock.close()
    if message == b"p" and len(fds) == 1:
        return conn, fds[0]
    for fd in fds:
        os.close(fd)
    try:
        header, _ = wire.recv_frame(conn)
        text = str(header.get("text", "no word"))
    except (EOFError, OSError, ValueError):
        text = "it ended without a word"
    conn.close()
    raise refusal(f"a sandbox for its worker (starting one failed: {text})")


def start() -> str:
    """Start a server for this process (it ends when this process does); returns its socket."""
    folder = tempfile.mkdtemp(prefix="pbrl-bench-sealed-")
    path = os.path.join(folder, "server.sock")
    env = {k: v for k, v in os.environ.items() if not k.startswith(HIDDEN_PREFIXES)}
    server = subprocess.Popen([sys.executable, "-m", "pbrl_bench.sealed.forkserver", path], cwd=folder, env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert server.stdout is not None
    line = server.stdout.readline().decode(errors="replace")
    if line.startswith(REFUSAL):
        server.stdin.close()  # type: ignore[union-attr]
        server.wait()
        raise refusal(line[len(REFUSAL):].strip())
    if line != "ready\n":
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
    problem = sandbox.probe()
    if problem:
        sys.stdout.write(f"{REFUSAL}{problem}\n")
        sys.stdout.flush()
        return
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
                    _launch(conn)
                finally:
                    os._exit(0)
            conn.close()


def _launch(sock: socket.socket) -> None:
    """In the server's child: read the trial's start message, unshare the worker's namespaces,
    fork the worker (PID 1 there) into the rest of its sandbox, hand the trusted process a pidfd
    of it and wait for it."""
    from pbrl_bench.sealed import worker

    sock.recv(1)
    conn = Connection(os.dup(sock.fileno()))
    _, seal, path, limits = wire.recv(conn)
    try:
        hidden = sandbox.denied(seal)
        readable = sandbox.allowlist(hidden, [*sandbox.import_roots(), *path])
        uid = sandbox.WORKER_UID_BASE + os.getpid() % 1_000_000_000
        sandbox.enter_namespaces()
        go, ready = os.pipe()
        pid = os.fork()
    except Exception as exc:
        sock.sendall(b"e")
        wire.send_frame(conn, worker.failure(exc))
        return
    if pid == 0:
        os.close(ready)
        try:
            sandbox.private_mounts(limits, readable[0] + readable[1], hidden)
            os.chdir("/tmp")
            sandbox.confine(readable, limits, uid)
        except Exception as exc:
            os.read(go, 1)
            wire.send_frame(conn, worker.failure(sandbox.SandboxUnavailable(f"the sandbox did not start: {exc}")))
            os._exit(1)
        os.read(go, 1)  # the trusted process holds our pidfd
        os.close(go)
        sock.close()
        try:
            worker.serve(conn, seal, path)
        finally:
            os._exit(0)
    os.close(go)
    pidfd = os.pidfd_open(pid)
    socket.send_fds(sock, [b"p"], [pidfd])
    os.write(ready, b"g")
    os.close(ready)
    os.close(pidfd)
    sock.close()
    conn.close()
    os.waitpid(pid, 0)


if __name__ == "__main__":
    _serve(sys.argv[1])
