"""Messages between the trusted process and a sealed worker: pickles over a connection.

Not ``Connection.send``: its pickler sends torch tensors as shared memory, which a worker
would have to fetch back from the trusted process. The trusted process unpickles a worker's
messages with :class:`Restricted`, so they can hold data and harness or learner objects but
cannot run a strategy's code there.
"""

from __future__ import annotations

import io
import pickle
from multiprocessing.connection import Connection
from typing import Any

SAFE = {("builtins", name) for name in ("bool", "bytearray", "complex", "dict", "float", "frozenset", "int",
                                       "list", "object", "range", "set", "slice", "str", "tuple")} | {
    ("collections", name) for name in ("OrderedDict", "defaultdict", "deque")} | {
    ("copyreg", "_reconstructor"), ("torch._utils", "_rebuild_tensor_v2"), ("torch._utils", "_rebuild_parameter"),
    ("torch.storage", "_load_from_bytes"),
}
"""Globals any message may name besides its allowed modules."""
TRUSTED_MODULES = ("numpy", "pbrl_bench.api", "pbrl_bench.mdp", "pbrl_bench.models")


class RefusedMessage(pickle.UnpicklingError):
    """A worker's message names a global outside the allowed modules."""


class Restricted(pickle.Unpickler):
    """Unpickles only globals of ``modules`` (and their submodules) and :data:`SAFE`."""

    def __init__(self, data: bytes, modules: tuple[str, ...]):
        super().__init__(io.BytesIO(data))
        self.modules = modules

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in SAFE or any(module == m or module.startswith(m + ".") for m in self.modules):
            return super().find_class(module, name)
        raise RefusedMessage(f"{module}.{name}")


def send(conn: Connection, message: Any) -> None:
    conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))


def recv(conn: Connection, modules: tuple[str, ...] | None = None) -> Any:
    """The next message; ``modules``: unpickle it restricted to them (a worker's message)."""
    data = conn.recv_bytes()
    return pickle.loads(data) if modules is None else Restricted(data, modules).load()
