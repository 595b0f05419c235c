"""The trusted process's side of sealed mode: the seal of a trial and the handle on its worker."""

from __future__ import annotations

import importlib.util
import io
import os
import pickle
import sys
from collections.abc import Callable, Mapping
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.trajectories import PreferencePairs
from pbrl_bench.experiment.datasets import data_dir
from pbrl_bench.run import registry
from pbrl_bench.sealed import forkserver, wire
from pbrl_bench.sealed.audit import DATASET_READERS, IntegrityError, Seal


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a sealed worker (the cause of its re-raise)."""

    def __str__(self) -> str:
        return str(self.args[0])


def environment_modules(env: Environment) -> list[str]:
    """Every installed environment's module (named by its entry point, not imported) and ``env``'s."""
    modules = {type(env).__module__}
    for info in registry.registry()["environment"].values():
        target = info.target
        modules.add(target.partition(":")[0] if isinstance(target, str) else target.__module__)
    return sorted(modules)


def _source(module: str) -> str | None:
    loaded = sys.modules.get(module)
    try:
        origin = getattr(loaded, "__file__", None) or getattr(importlib.util.find_spec(module), "origin", None)
    except (ImportError, ValueError):
        return None
    return os.path.realpath(origin) if origin else None


def seal_of(env: Environment, run_folder: Path | None) -> Seal:
    """What the trial's worker may not touch: the environment modules and their files, the dataset
    folders and ``run_folder``."""
    modules = environment_modules(env)
    files = tuple((module, path) for module in modules if (path := _source(module)))
    folders = [("dataset folder", data_dir()), ("dataset folder", Path.home() / ".minari")]
    if os.environ.get("MINARI_DATASETS_PATH"):
        folders.append(("dataset folder", Path(os.environ["MINARI_DATASETS_PATH"])))
    if run_folder is not None:
        folders.append(("run folder", run_folder))
    return Seal((*modules, *DATASET_READERS), files,
                tuple((what, os.path.realpath(path.expanduser())) for what, path in folders))


class _Recorder(pickle.Unpickler):
    """Unpickles, recording the module of every class and function it looks up."""

    def __init__(self, data: bytes):
        super().__init__(io.BytesIO(data))
        self.modules: set[str] = set()

    def find_class(self, module: str, name: str) -> Any:
        self.modules.add(module)
        return super().find_class(module, name)


def check_parts(parts: Mapping[str, object], seal: Seal) -> None:
    """A one-line error naming the first of ``parts`` (``{what: object}``) a sealed worker could not
    hold: one that does not pickle, or refers to an environment module or a dataset reader."""
    for what, part in parts.items():
        try:
            recorder = _Recorder(pickle.dumps(part, protocol=pickle.HIGHEST_PROTOCOL))
            recorder.load()
        except Exception as exc:
            raise PbrlBenchError(f"sealed mode: the {what} cannot be sent to a worker ({type(exc).__name__}: "
                                 f"{exc}); see docs/architecture.md, 'Sealed mode', or use --unsealed") from None
        for module in sorted(recorder.modules):
            if seal.violation("import", (module,)):
                raise PbrlBenchError(f"sealed mode: the {what} is defined in {module}, which a sealed worker may "
                                     "not import; define it in a module of its own (docs/architecture.md, "
                                     "'Sealed mode') or run with --unsealed")


class SealedSide:
    """A sealed worker running a strategy's :class:`~pbrl_bench.experiment.strategy_side.StrategySide`,
    seen from the trusted process through the same calls.

    serve: ``{name: function}`` answering the worker's requests (an online strategy's
    ``rollout(policy, n, rng) -> (trajectories, rng)`` and ``refit(data) -> model``).
    learner: the trial's learner; the worker's messages may hold objects of its package and its
    ``policy_modules`` (its policies) besides data and harness objects
    (:data:`~pbrl_bench.sealed.wire.TRUSTED_MODULES`).
    """

    def __init__(self, strategy: str, seal: Seal, payload: tuple, serve: Mapping[str, Callable[..., Any]],
                 learner: object):
        self.strategy, self.serve = strategy, serve
        package = type(learner).__module__.rpartition(".")[0] or type(learner).__module__
        self.modules = (*wire.TRUSTED_MODULES, package, *getattr(learner, "policy_modules", ()))
        self.conn: Connection = forkserver.connect()
        wire.send(self.conn, (seal, [p or os.getcwd() for p in sys.path]))
        wire.send(self.conn, payload)
        self.online: bool = self._answer()

    def select(self, n_pairs: int) -> PreferencePairs:
        return self._call("select", n_pairs)

    def add(self, judged: PreferencePairs, labels: Any, n_queries: int) -> None:
        self._call("add", judged, labels, n_queries)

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
                message = wire.recv(self.conn, self.modules)
            except (EOFError, OSError):
                raise PbrlBenchError(f"the sealed worker of strategy {self.strategy!r} ended without "
                                     "answering") from None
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
