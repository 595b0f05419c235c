"""Messages between the trusted process and a sealed worker: pickles over a connection.

Not ``Connection.send``: its pickler sends torch tensors as shared memory, which a worker
would have to fetch back from the trusted process. Objects both sides hold (the learned model)
cross by name, not by value (``shared``). The trusted process unpickles a worker's messages
with :class:`Restricted`, so they can hold data and harness or learner objects but cannot run
a strategy's code there.
"""

from __future__ import annotations

import inspect
import io
import pickle
from collections.abc import Mapping
from multiprocessing.connection import Connection
from typing import Any

SAFE = {("builtins", name) for name in ("bool", "bytearray", "complex", "dict", "float", "frozenset", "int",
                                       "list", "object", "range", "set", "slice", "str", "tuple")} | {
    ("collections", name) for name in ("OrderedDict", "defaultdict", "deque")} | {
    ("copyreg", "_reconstructor"), ("torch._utils", "_rebuild_tensor_v2"), ("torch._utils", "_rebuild_parameter"),
    ("torch.storage", "_load_from_bytes"),
}
"""Globals any message may name besides the classes of its allowed modules."""
NUMPY_REBUILDERS = ("_frombuffer", "_reconstruct", "scalar", "__generator_ctor", "__bit_generator_ctor",
                    "__randomstate_ctor")
TRUSTED_MODULES = ("numpy", "pbrl_bench.api", "pbrl_bench.mdp", "pbrl_bench.models")


class RefusedMessage(pickle.UnpicklingError):
    """A worker's message names a global a restricted unpickler refuses."""


def _method(obj: object, name: str) -> Any:
    """``getattr`` as a pickled bound method uses it: a public method of an instance only."""
    value = getattr(obj, name)
    if isinstance(obj, type) or name.startswith("_") or not inspect.ismethod(value):
        owner = obj.__name__ if isinstance(obj, type) else f"{type(obj).__name__} instance"
        raise RefusedMessage(f"getattr({owner}, {name!r})")
    return value


class Restricted(pickle.Unpickler):
    """Unpickles only the classes of ``modules`` (and their submodules), numpy's rebuilders,
    :data:`SAFE` and bound methods; ``shared`` resolves the names of objects both sides hold."""

    def __init__(self, data: bytes, modules: tuple[str, ...], shared: Mapping[str, object]):
        super().__init__(io.BytesIO(data))
        self.modules, self.shared = modules, shared

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == ("builtins", "getattr"):
            return _method
        if (module, name) in SAFE or (module.startswith("numpy") and (
                name in NUMPY_REBUILDERS or name.startswith("__pyx_unpickle_"))):
            return super().find_class(module, name)
        if any(module == m or module.startswith(m + ".") for m in self.modules):
            found = super().find_class(module, name)
            if isinstance(found, type):
                return found
        raise RefusedMessage(f"{module}.{name}")

    def persistent_load(self, pid: Any) -> Any:
        return self.shared[pid]


class _Sharing(pickle.Pickler):
    def __init__(self, file: io.BytesIO, shared: Mapping[str, object]):
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.names = {id(obj): name for name, obj in shared.items()}

    def persistent_id(self, obj: Any) -> str | None:
        return self.names.get(id(obj))


def send(conn: Connection, message: Any, shared: Mapping[str, object] | None = None) -> None:
    """Send ``message``; objects in ``shared`` (``{name: object}``) cross as their names."""
    buffer = io.BytesIO()
    _Sharing(buffer, shared or {}).dump(message)
    conn.send_bytes(buffer.getvalue())


def recv(conn: Connection, modules: tuple[str, ...] | None = None, shared: Mapping[str, object] | None = None
         ) -> Any:
    """The next message; ``modules``: unpickle it restricted to them (a worker's message);
    ``shared``: the objects its names stand for."""
    data = conn.recv_bytes()
    if modules is None:
        return pickle.loads(data)
    return Restricted(data, modules, shared or {}).load()
