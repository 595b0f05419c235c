"""Messages between the trusted process and a sealed worker: plain pickles over a connection.

Not ``Connection.send``: its pickler sends torch tensors as shared memory, which a worker
would have to fetch back from the trusted process.
"""

from __future__ import annotations

import pickle
from multiprocessing.connection import Connection
from typing import Any


def send(conn: Connection, message: Any) -> None:
    conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))


def recv(conn: Connection) -> Any:
    return pickle.loads(conn.recv_bytes())
