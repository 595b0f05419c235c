"""The trusted process's handle on a sealed worker."""

from __future__ import annotations

import functools
import inspect
import os
import signal
import sys
from collections.abc import Callable, Mapping
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from pbrl_bench.api.environment import UNDECLARED_TRIAL_MB, Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs, Trajectories
from pbrl_bench.experiment.strategy_side import SideParts
from pbrl_bench.sealed import forkserver, wire
from pbrl_bench.sealed.audit import IntegrityError, Seal
from pbrl_bench.sealed.replies import Checker
from pbrl_bench.sealed.sandbox import Limits

TIMEOUT_VARIABLE = "PBRL_BENCH_SEALED_TIMEOUT"
"""Seconds one call of a sealed worker may take (``select``, ``refit``, ``policy``, ``returns``,
one act of a rollout), default :data:`DEFAULT_TIMEOUT`."""
DEFAULT_TIMEOUT = 4 * 3600.0
"""Four hours: far above the longest call of the paper's strategies (a HalfCheetah PbOP
``select`` trains a SAC agent per reward member)."""
MAX_ROLLOUTS = 1_000_000
"""Episodes one ``rollout`` request may ask for."""


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a sealed worker (the cause of its re-raise)."""

    def __str__(self) -> str:
        return str(self.args[0])


class SealedWorkerDied(RuntimeError):
    """The sealed worker process ended without answering (killed, out of memory): the trial is
    retried like one whose own worker died, not recorded as failed."""


class SealedTimeout(PbrlBenchError):
    """A sealed worker took longer than its timeout over one call; it has been killed."""


def call_timeout() -> float:
    """The per-call timeout, seconds (:data:`TIMEOUT_VARIABLE`)."""
    value = os.environ.get(TIMEOUT_VARIABLE, "")
    try:
        seconds = float(value) if value else DEFAULT_TIMEOUT
    except ValueError:
        raise PbrlBenchError(f"{TIMEOUT_VARIABLE} must be a number of seconds, got {value!r}") from None
    if not seconds > 0:
        raise PbrlBenchError(f"{TIMEOUT_VARIABLE} must be positive, got {value!r}")
    return seconds


def declared_online(factory: Any) -> bool:
    """Whether a strategy factory's class declares ``online = True``, read without running any of
    its code (no descriptor, no metaclass): the trusted process serves rollouts on this alone."""
    while isinstance(factory, functools.partial):
        factory = factory.func
    if not isinstance(factory, type):
        return False
    return inspect.getattr_static(factory, "online", False) is True


class _RemotePolicy(Policy):
    """An online strategy's policy during a rollout: it acts in the worker, on the observations the
    trusted process sends, with the strategy's generator (its state crosses both ways)."""

    def __init__(self, side: SealedSide):
        self.side = side

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        wire.send(self.side.conn, ("act", np.asarray(obs), int(t), wire.rng_state(rng)))
        header, arrays = self.side._answer("acted")
        actions = self.side.checker.actions(arrays, len(obs))
        rng.bit_generator.state = self.side._generator(header.get("rng"), "act").bit_generator.state
        return actions


class SealedSide:
    """A sealed worker running a strategy's :class:`~pbrl_bench.experiment.strategy_side.StrategySide`,
    seen from the trusted process through the same calls.

    serve: ``{name: function}`` answering an online strategy's requests
    (``rollout(policy, n, rng) -> trajectories`` and ``refit(data) -> model``); an offline one's
    requests fail its trial. parts: what the worker builds the side from (the factory's class
    says whether the strategy is online; the context's learner rebuilds the policies of its own
    kinds). model: this process's copy of the learned model the worker holds. checker: checks the worker's replies.
    limits: the worker's sandbox limits.
    """

    def __init__(self, strategy: str, seal: Seal, parts: SideParts, serve: Mapping[str, Callable[..., Any]],
                 model: Callable[[], object], checker: Checker, limits: Limits):
        self.strategy, self.serve, self.model, self.learner = strategy, serve, model, parts.context.learner
        self.checker, self.limits, self.timeout = checker, limits, call_timeout()
        self.online = declared_online(parts.factory)
        self.pidfd: int | None = None
        self.conn: Connection
        self.conn, self.pidfd = forkserver.connect(seal, [p or os.getcwd() for p in sys.path], limits)
        try:
            wire.send(self.conn, parts)
            header, _ = self._answer("ready")
            if header.get("online") is not self.online:
                raise self._fail(f"its worker says online={str(header.get('online'))[:20]}, its class declares "
                                 f"online={self.online}")
        except BaseException:
            self.close()
            raise

    def select(self, n_pairs: int) -> PreferencePairs:
        header, arrays = self._call("select", n_pairs)
        return self.checker.pairs(header, arrays, n_pairs)

    def add(self, pairs: PreferencePairs, judged: PreferencePairs, labels: Any, n_queries: int) -> None:
        self._call("add", pairs, judged, labels, n_queries)

    def refit(self) -> None:
        self._call("refit")

    def policy(self, preview: bool = False) -> Policy:
        header, arrays = self._call("policy", preview)
        return self.checker.policy(header, arrays, self.model(), self.learner)

    def returns(self, trajectories: Trajectories) -> np.ndarray:
        header, arrays = self._call("returns", trajectories)
        return self.checker.returns(arrays, len(trajectories))

    def close(self) -> None:
        """Hang up and kill the worker: as PID 1 of its namespace, everything it forked ends too."""
        self.conn.close()
        self._kill()

    def _kill(self) -> None:
        if self.pidfd is None:
            return
        try:
            signal.pidfd_send_signal(self.pidfd, signal.SIGKILL)
        except ProcessLookupError:
            pass
        finally:
            os.close(self.pidfd)
            self.pidfd = None

    def _call(self, method: str, *args: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        wire.send(self.conn, (method, args))
        return self._answer(method)

    def _fail(self, what: str) -> IntegrityError:
        return IntegrityError(f"sealed strategy {self.strategy!r} failed integrity: {what}")

    def _generator(self, state: Any, call: str) -> np.random.Generator:
        try:
            return wire.generator_of(state)
        except wire.MalformedFrame as exc:
            raise self.checker.fail(f"{call} with {exc}") from None

    def _frame(self, expected: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        try:
            if not self.conn.poll(self.timeout):
                self._kill()
                raise SealedTimeout(f"sealed strategy {self.strategy!r} did not answer {expected} within "
                                    f"{self.timeout:g} s ({TIMEOUT_VARIABLE}); its worker was killed")
            return wire.recv_frame(self.conn)
        except wire.MalformedFrame as exc:
            raise self._fail(f"it answered with {exc}, which the trusted process does not read "
                             "(replies are frames of JSON and plain arrays)") from None
        except (EOFError, ConnectionError):
            raise SealedWorkerDied(f"the sealed worker process has died without answering (strategy "
                                   f"{self.strategy!r})") from None
        except OSError as exc:
            if "message length" in str(exc):
                raise self.checker.fail(f"{expected} with a frame longer than {wire.MAX_FRAME} bytes") from None
            raise SealedWorkerDied(f"the sealed worker process has died without answering (strategy "
                                   f"{self.strategy!r}: {exc})") from None

    def _answer(self, expected: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The worker's answer to ``expected`` (a call, ``ready`` or ``acted``), serving an online
        strategy's requests meanwhile."""
        while True:
            header, arrays = self._frame(expected)
            kind = header.get("type")
            if kind == "integrity":
                raise self._fail(str(header.get("what"))[:2000])
            if kind == "error":
                raise self._error(header)
            if kind == "ask" and expected != "acted":
                self._serve(header, arrays)
                continue
            if (kind == "ok" and header.get("call") == expected) or (kind == expected in ("ready", "acted")):
                return header, arrays
            raise self._fail(f"it answered a {str(kind)[:40]!r} frame where {expected} was due")

    def _error(self, header: Mapping[str, Any]) -> Exception:
        name, text = str(header.get("name"))[:100], str(header.get("text"))
        cause = RemoteTraceback(str(header.get("trace")))
        if name == "MemoryError":
            error: Exception = PbrlBenchError(
                f"sealed strategy {self.strategy!r} ran out of memory: its worker may use {self.limits.memory_mb} "
                "MiB (twice the environment's trial_memory_mb, docs/architecture.md 'Sealed mode')")
        elif name == "SandboxUnavailable":
            error = forkserver.refusal(f"a sandbox for its worker ({text})")
        elif header.get("bad_input") is True:
            error = PbrlBenchError(text)
        else:
            error = RuntimeError(f"{name}: {text}")
        error.__cause__ = cause
        return error

    def _serve(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> None:
        what = header.get("what")
        if what not in ("rollout", "refit"):
            raise self._fail(f"it asked for {str(what)[:40]!r}, which the trusted process does not serve")
        if not self.online:
            raise self._fail(f"it asked for a {what} in the true environment, which an offline strategy may not")
        if what == "rollout":
            n = header.get("n")
            if type(n) is not int or not 1 <= n <= MAX_ROLLOUTS:
                raise self.checker.fail(f"rollout with n = {str(n)[:40]} (1 to {MAX_ROLLOUTS} episodes)")
            rng = self._generator(header.get("rng"), "rollout")
            policy: Policy = (_RemotePolicy(self) if "policy" not in header
                              else self.checker.policy(header, arrays, self.model(), self.learner))
            trajectories = self.serve["rollout"](policy, n, rng)
            wire.send(self.conn, ("rolled", trajectories, wire.rng_state(rng)))
        else:
            data = self.checker.trajectories(header, arrays, "data", "refit")
            wire.send(self.conn, ("refitted", self.serve["refit"](data)))


MEMORY_FACTOR, MEMORY_FLOOR_MB = 2, 4096
"""A worker's memory limit: ``MEMORY_FACTOR`` times the environment's ``trial_memory_mb`` (the
whole trial's peak), at least ``MEMORY_FLOOR_MB`` (the address space torch's libraries map)."""


def worker_limits(env: Environment) -> Limits:
    """The sandbox limits of a trial's worker in ``env``."""
    declared = env.trial_memory_mb or UNDECLARED_TRIAL_MB
    return Limits(memory_mb=max(MEMORY_FACTOR * int(declared), MEMORY_FLOOR_MB))


def open_side(strategy: str, env: Any, run_folder: Any, parts: SideParts, serve: Mapping[str, Callable[..., Any]],
              model: Callable[[], object]) -> SealedSide:
    """A sealed worker for a trial of ``strategy`` in ``env``: the seal computed, the parts it is
    sent checked (one line for any it could not hold), its replies checked against ``env``'s
    spaces and horizon. parts: what the worker builds the strategy's side from."""
    from pbrl_bench.sealed.seal import check_parts, seal_of

    seal = seal_of(env, run_folder)
    check_parts({"featurizer": parts.context.featurize, "learned model": parts.context.model,
                 "learner": parts.context.learner, f"strategy {strategy!r}": parts.factory}, seal)
    checker = Checker(strategy, env.observation_space, env.action_space, max(env.horizon, env.query_length or 0))
    return SealedSide(strategy, seal, parts, serve, model, checker, worker_limits(env))
