"""A sealed worker: the strategy's side of one trial, in a process without ground truth.

The trusted process sends the :class:`~pbrl_bench.sealed.audit.Seal` first; its hook is
installed before the second message (the strategy, its parameters and its context's parts) is
unpickled, so the strategy's modules are imported under it. Then each message is one call of
:class:`~pbrl_bench.experiment.strategy_side.StrategySide`, answered ``("ok", result)`` or
``("error", type name, message, is a PbrlBenchError, traceback)``; while answering, the worker
may send ``("ask", "rollout" | "refit", args)`` and wait for the reply; the audit hook sends
``("integrity", what)`` and ends it. It ends when the trusted process hangs up.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
import torch

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.strategy import ElicitationContext, OnlineContext
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.strategy_side import StrategySide
from pbrl_bench.models.reward import REWARD_KINDS, RewardEnsemble
from pbrl_bench.sealed import audit, wire

CALLS = ("select", "add", "refit", "policy")


class SealedOnlineContext(OnlineContext):
    """An online strategy's context in a sealed worker: it has no ``env``; ``rollout`` and the
    transition refits of ``add_experience`` run in the trusted process."""

    def __init__(self, *args: Any, ask: Callable[..., Any], **kwargs: Any):
        super().__init__(*args, env=None, refit=lambda data, previous: ask("refit", data), **kwargs)
        self._ask = ask

    def rollout(self, policy: Policy, n: int) -> Trajectories:
        trajectories, rng = self._ask("rollout", policy, n, self.rng)
        self.rng.bit_generator.state = rng.bit_generator.state
        return trajectories


def warm_up() -> None:
    """Fit a tiny reward ensemble of each kind: torch's first-use costs (autograd, Adam) are then
    paid once by the server, not by every worker it forks."""
    torch.set_num_threads(1)
    feats, mask = np.eye(2, dtype=np.float32)[None, :, :], np.ones((1, 2), bool)
    for kind in REWARD_KINDS:
        ensemble = RewardEnsemble(2, kind=kind, steps=2)  # type: ignore[arg-type]
        ensemble.fit(feats, mask, feats[:, ::-1], mask, np.zeros(1), np.random.default_rng(0))


def _failure(exc: BaseException) -> tuple[str, str, str, bool, str]:
    """An exception as plain strings: ``("error", type name, message, is a PbrlBenchError, traceback)``."""
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return "error", type(exc).__name__, str(exc), isinstance(exc, PbrlBenchError), text


def _side(conn: Connection, payload: tuple) -> StrategySide:
    factory, params, args, kwargs, bootstrap, final = payload
    strategy = factory(**params)

    def ask(name: str, *values: Any) -> Any:
        wire.send(conn, ("ask", name, values), {"model": context.model})
        return wire.recv(conn)

    context: ElicitationContext = (SealedOnlineContext(*args, ask=ask, **kwargs) if strategy.online
                                   else ElicitationContext(*args, **kwargs))
    return StrategySide(strategy, context, bootstrap, final)


def serve(conn: Connection) -> None:
    """Seal this process, build the strategy's side, answer calls until EOF."""
    seal, path = wire.recv(conn)
    sys.path[:] = path
    audit.install(seal, lambda what: wire.send(conn, ("integrity", what)))
    torch.set_num_threads(1)
    try:
        side = _side(conn, wire.recv(conn))
    except Exception as exc:
        wire.send(conn, _failure(exc))
        return
    wire.send(conn, ("ok", side.online))
    while True:
        try:
            method, args = wire.recv(conn)
        except EOFError:
            return
        try:
            result = getattr(side, CALLS[CALLS.index(method)])(*args)
        except Exception as exc:
            wire.send(conn, _failure(exc))
        else:
            wire.send(conn, ("ok", result), {"model": side.context.model})
