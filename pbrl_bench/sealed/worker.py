"""A sealed worker: the strategy's side of one trial, in a process without ground truth.

The fork server has put it in its sandbox (``sealed/sandbox.py``) and hands it the
:class:`~pbrl_bench.sealed.audit.Seal`, whose hook is installed before the trial's payload (the
strategy, its parameters and its context's parts) is unpickled, so the strategy's modules are
imported under both. Then each message is one call of
:class:`~pbrl_bench.experiment.strategy_side.StrategySide`. The worker answers in frames
(``wire.send_frame``, schemas in ``sealed/replies.py``), never pickles: ``{"type": "ok", "call":
...}`` with the result's arrays, ``{"type": "error", ...}`` (type name, message, whether it is a
``PbrlBenchError``, traceback), or, from the audit hook, ``{"type": "integrity", "what": ...}``.
While answering, an online strategy's worker may ask for ``rollout`` (sending a plain tabular
policy's table with it; any other policy acts, ``act`` -> ``acted``, for each decision of the
rollout in the trusted process) and ``refit``. It ends when
the trusted process hangs up.
"""

from __future__ import annotations

import sys
import traceback
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
import torch

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import Policy, TabularPolicy
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.context import ContextParts, TrialOnlineContext
from pbrl_bench.experiment.strategy_side import SideParts, StrategySide
from pbrl_bench.models.reward import REWARD_KINDS, RewardEnsemble
from pbrl_bench.sealed import audit, wire
from pbrl_bench.sealed.replies import pairs_message, policy_message, trajectories_message

CALLS = ("select", "add", "refit", "policy", "returns")
TEXT_LIMIT = 1 << 16
"""Characters of an error's message and traceback that cross."""


class _Asker:
    """The worker's requests to the trusted process (an online strategy's only)."""

    def __init__(self, conn: Connection):
        self.conn = conn

    def rollout(self, policy: Policy, n: int, rng: np.random.Generator) -> Trajectories:
        """``n`` episodes of ``policy`` in the true environment. A plain :class:`TabularPolicy`
        crosses once, as its table, and acts in the trusted process on the same generator draws;
        any other policy acts here, one ``act`` per decision."""
        header: dict[str, Any] = {"type": "ask", "what": "rollout", "n": int(n), "rng": wire.rng_state(rng)}
        arrays: dict[str, np.ndarray] = {}
        if type(policy) is TabularPolicy:
            header["policy"], arrays = {"kind": "tabular"}, {"policy.probs": policy.probs}
        wire.send_frame(self.conn, header, arrays)
        while True:
            message = wire.recv(self.conn)
            if message[0] == "act":
                _, obs, t, state = message
                acting = wire.generator_of(state)
                actions = np.asarray(policy.act(obs, t, acting))
                wire.send_frame(self.conn, {"type": "acted", "rng": wire.rng_state(acting)}, {"actions": actions})
                continue
            _, trajectories, state = message
            rng.bit_generator.state = wire.generator_of(state).bit_generator.state
            return trajectories

    def refit(self, data: Trajectories) -> Any:
        header, arrays = trajectories_message(data, "data")
        wire.send_frame(self.conn, {"type": "ask", "what": "refit", **header}, arrays)
        return wire.recv(self.conn)[1]


class SealedOnlineContext(TrialOnlineContext):
    """An online strategy's context in a sealed worker: it has no ``env``; its rollouts and the
    transition refits of ``add_experience`` run in the trusted process."""

    def __init__(self, parts: ContextParts, ask: _Asker):
        super().__init__(parts, env=None, refit=lambda data, previous: ask.refit(data))
        self._ask = ask

    def _roll(self, policy: Policy, n: int) -> Trajectories:
        return self._ask.rollout(policy, n, self.rng)


def warm_up() -> None:
    """Fit a tiny reward ensemble of each kind: torch's first-use costs (autograd, Adam) are then
    paid once by the server, not by every worker it forks."""
    torch.set_num_threads(1)
    feats, mask = np.eye(2, dtype=np.float32)[None, :, :], np.ones((1, 2), bool)
    for kind in REWARD_KINDS:
        ensemble = RewardEnsemble(2, kind=kind, steps=2)  # type: ignore[arg-type]
        ensemble.fit(feats, mask, feats[:, ::-1], mask, np.zeros(1), np.random.default_rng(0))


def failure(exc: BaseException) -> dict[str, Any]:
    """An exception as an ``error`` frame's header."""
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return {"type": "error", "name": type(exc).__name__, "text": str(exc)[:TEXT_LIMIT],
            "bad_input": isinstance(exc, PbrlBenchError), "trace": text[-TEXT_LIMIT:]}


def _side(conn: Connection, parts: SideParts) -> StrategySide:
    return parts.build(lambda context: SealedOnlineContext(context, _Asker(conn)))


def _result(side: StrategySide, method: str, result: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    if method == "select":
        return pairs_message(result)
    if method == "policy":
        return policy_message(result, side.context.model, side.context.learner)
    if method == "returns":
        return {}, {"returns": np.asarray(result)}
    return {}, {}


def serve(conn: Connection, seal: audit.Seal, path: list[str]) -> None:
    """Seal this process (its sandbox is already on), build the strategy's side, answer calls
    until EOF."""
    sys.path[:] = path
    audit.install(seal, lambda what: wire.send_frame(conn, {"type": "integrity", "what": what[:TEXT_LIMIT]}))
    torch.set_num_threads(1)
    try:
        side = _side(conn, wire.recv(conn))
    except Exception as exc:
        wire.send_frame(conn, failure(exc))
        return
    wire.send_frame(conn, {"type": "ready", "online": side.online})
    while True:
        try:
            method, args = wire.recv(conn)
        except EOFError:
            return
        try:
            result = getattr(side, CALLS[CALLS.index(method)])(*args)
            header, arrays = _result(side, method, result)
        except Exception as exc:
            wire.send_frame(conn, failure(exc))
        else:
            wire.send_frame(conn, {"type": "ok", "call": method, **header}, arrays)
