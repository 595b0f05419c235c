"""The trusted process's handle on a sealed worker."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from multiprocessing.connection import Connection
from typing import Any

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs
from pbrl_bench.sealed import forkserver, wire
from pbrl_bench.sealed.audit import IntegrityError, Seal


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a sealed worker (the cause of its re-raise)."""

    def __str__(self) -> str:
        return str(self.args[0])


class SealedWorkerDied(RuntimeError):
    """The sealed worker process ended without answering (killed, out of memory): the trial is
    retried like one whose own worker died, not recorded as failed."""


class SealedSide:
    """A sealed worker running a strategy's :class:`~pbrl_bench.experiment.strategy_side.StrategySide`,
    seen from the trusted process through the same calls.

    serve: ``{name: function}`` answering the worker's requests (an online strategy's
    ``rollout(policy, n, rng) -> (trajectories, rng)`` and ``refit(data) -> model``).
    learner: the trial's learner; the worker's messages may hold objects of its package and its
    ``policy_modules`` (its policies) besides data and harness objects
    (:data:`~pbrl_bench.sealed.wire.TRUSTED_MODULES`). model: this process's copy of the
    learned model the worker holds (its policies refer to it by name, not by value).
    """

    def __init__(self, strategy: str, seal: Seal, payload: tuple, serve: Mapping[str, Callable[..., Any]],
                 learner: object, model: Callable[[], object]):
        self.strategy, self.serve, self.model = strategy, serve, model
        package = type(learner).__module__.rpartition(".")[0] or type(learner).__module__
        self.modules = (*wire.TRUSTED_MODULES, package, *getattr(learner, "policy_modules", ()))
        self.conn: Connection = forkserver.connect()
        wire.send(self.conn, (seal, [p or os.getcwd() for p in sys.path]))
        wire.send(self.conn, payload)
        self.online: bool = self._answer()

    def select(self, n_pairs: int) -> PreferencePairs:
        return self._call("select", n_pairs)

    def add(self, pairs: PreferencePairs, judged: PreferencePairs, labels: Any, n_queries: int) -> None:
        self._call("add", pairs, judged, labels, n_queries)

    def refit(self) -> None:
        self._call("refit")

    def policy(self, preview: bool = False) -> Policy:
        return self._call("policy", preview)

    def close(self) -> None:
        self.conn.close()

    def _call(self, method: str, *args: Any) -> Any:
        wire.send(self.conn, (method, args))
        return self._answer()

    def _answer(self) -> Any:
        while True:
            try:
                message = wire.recv(self.conn, self.modules, {"model": self.model()})
            except (EOFError, OSError):
                raise SealedWorkerDied(f"the sealed worker process has died without answering (strategy "
                                       f"{self.strategy!r})") from None
            except wire.RefusedMessage as exc:
                raise IntegrityError(f"sealed strategy {self.strategy!r} failed integrity: it answered with "
                                     f"{exc}, which the trusted process does not unpickle") from None
            if message[0] == "ok":
                return message[1]
            if message[0] == "ask":
                wire.send(self.conn, self.serve[message[1]](*message[2]))
            elif message[0] == "integrity":
                raise IntegrityError(f"sealed strategy {self.strategy!r} failed integrity: {message[1]}")
            else:
                _, name, text, bad_input, trace = message
                error = PbrlBenchError(text) if bad_input else RuntimeError(f"{name}: {text}")
                raise error from RemoteTraceback(trace)
