"""Messages between the trusted process and a sealed worker.

Trusted process -> worker: pickles (``send``/``recv``; the worker may trust what the trusted
process sends it). Worker -> trusted process: *frames* (``send_frame``/``recv_frame``), a JSON
header and raw numpy arrays of plain numeric dtypes, never a pickle: reading one runs no code of
the worker's choosing (no ``find_class``, no ``torch.load``, no ``allow_pickle``). What each frame
may hold is checked by its reader (``pbrl_bench/sealed/replies.py``): its type, its header's
fields and the arrays' names, dtypes, shapes and values.
"""

from __future__ import annotations

import json
import pickle
import struct
from collections.abc import Mapping
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

DTYPES = frozenset({"|b1", "|i1", "|u1", "<i2", "<u2", "<i4", "<u4", "<i8", "<u8", "<f2", "<f4", "<f8"})
"""The dtypes an array of a frame may have (little-endian numbers and booleans; no objects)."""
MAX_FRAME = 1 << 30
"""The largest frame the trusted process reads, bytes; a longer one fails the trial."""
MAX_HEADER = 1 << 22
_LENGTH = struct.Struct("<I")

Arrays = Mapping[str, np.ndarray]


class MalformedFrame(ValueError):
    """A worker's frame that is not a JSON header and arrays of the allowed dtypes."""


def send(conn: Connection, message: Any) -> None:
    """Trusted process -> worker: ``message`` pickled."""
    conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))


def recv(conn: Connection) -> Any:
    """The worker's side of :func:`send`."""
    return pickle.loads(conn.recv_bytes())


def send_frame(conn: Connection, header: Mapping[str, Any], arrays: Arrays | None = None) -> None:
    """Worker -> trusted process: ``header`` (JSON-able; no NaN) and ``arrays`` by name."""
    specs, blobs = [], []
    for name, array in (arrays or {}).items():
        array = np.ascontiguousarray(array)
        if array.dtype.str not in DTYPES:
            array = array.astype(array.dtype.newbyteorder("<"))
        if array.dtype.str not in DTYPES:
            raise TypeError(f"array {name!r} of dtype {array.dtype} cannot cross to the trusted process")
        specs.append([name, array.dtype.str, list(array.shape)])
        blobs.append(array.tobytes())
    head = json.dumps({"header": dict(header), "arrays": specs}, allow_nan=False).encode()
    conn.send_bytes(_LENGTH.pack(len(head)) + head + b"".join(blobs))


def _no_constant(name: str) -> None:
    raise MalformedFrame(f"a {name} in the header")


def parse_frame(data: bytes) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """A frame's header and arrays (copies, writable); :class:`MalformedFrame` otherwise."""
    if len(data) < _LENGTH.size:
        raise MalformedFrame("a frame shorter than its length field")
    (size,) = _LENGTH.unpack_from(data)
    if size > min(MAX_HEADER, len(data) - _LENGTH.size):
        raise MalformedFrame(f"a header of {size} bytes")
    try:
        head = json.loads(data[_LENGTH.size:_LENGTH.size + size], parse_constant=_no_constant)
    except (ValueError, RecursionError) as exc:
        raise MalformedFrame(f"a header that is not JSON ({type(exc).__name__})") from None
    if not isinstance(head, dict) or set(head) != {"header", "arrays"} or not isinstance(head["header"], dict) \
            or not isinstance(head["arrays"], list):
        raise MalformedFrame("a header without its two fields")
    arrays: dict[str, np.ndarray] = {}
    offset = _LENGTH.size + size
    for spec in head["arrays"]:
        if not (isinstance(spec, list) and len(spec) == 3 and isinstance(spec[0], str) and spec[1] in DTYPES
                and isinstance(spec[2], list) and len(spec[2]) <= 8
                and all(type(n) is int and 0 <= n < 1 << 40 for n in spec[2])):
            raise MalformedFrame(f"an array described as {str(spec)[:80]}")
        name, dtype, shape = spec[0], np.dtype(spec[1]), tuple(spec[2])
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if name in arrays or offset + nbytes > len(data):
            raise MalformedFrame(f"array {name[:40]!r} repeated or past the frame's end")
        count = int(np.prod(shape, dtype=np.int64))
        arrays[name] = np.frombuffer(data, dtype, count, offset).reshape(shape).copy()
        offset += nbytes
    if offset != len(data):
        raise MalformedFrame(f"{len(data) - offset} bytes past the last array")
    return head["header"], arrays


def recv_frame(conn: Connection) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The next frame from a worker (``OSError`` when it is longer than :data:`MAX_FRAME`)."""
    return parse_frame(conn.recv_bytes(MAX_FRAME))


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A generator's state as JSON-able data (its bit generator must be numpy's default, PCG64)."""
    state = rng.bit_generator.state
    if state.get("bit_generator") != "PCG64":
        raise TypeError(f"a {state.get('bit_generator')} generator cannot cross (PCG64 only)")
    return {"state": int(state["state"]["state"]), "inc": int(state["state"]["inc"]),
            "has_uint32": int(state["has_uint32"]), "uinteger": int(state["uinteger"])}


def generator_of(data: Any) -> np.random.Generator:
    """The PCG64 generator :func:`rng_state` described; :class:`MalformedFrame` for anything else."""
    if not (isinstance(data, dict) and set(data) == {"state", "inc", "has_uint32", "uinteger"}
            and all(type(v) is int for v in data.values()) and 0 <= data["state"] < 1 << 128
            and 0 <= data["inc"] < 1 << 128 and data["has_uint32"] in (0, 1) and 0 <= data["uinteger"] < 1 << 32):
        raise MalformedFrame("a generator state that is not PCG64's")
    rng = np.random.Generator(np.random.PCG64())
    rng.bit_generator.state = {"bit_generator": "PCG64", "state": {"state": data["state"], "inc": data["inc"]},
                               "has_uint32": data["has_uint32"], "uinteger": data["uinteger"]}
    return rng
