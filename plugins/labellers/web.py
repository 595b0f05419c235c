"""A person answering queries on a local web page (``human``), served by FastAPI/uvicorn.

The server binds 127.0.0.1 only, on a free port, and every request must carry the
session's random token (``?token=...``); the URL is printed when the first query is
asked. Answers are kept exactly as by ``human-terminal`` (``answers.jsonl``, replayed on
``--resume``), so a closed browser only has to reopen the URL, and a killed process
goes on with ``pbrl-bench elicit ... --resume``.
"""

from __future__ import annotations

import secrets
import socket
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pbrl_bench import SKIP, Environment, Labeller, PbrlBenchError, Queries, Trajectories

from .human import KEY_NAMES, LABELS, AnswerLog, query_key

PAGE = Path(__file__).with_name("human_page.html")


def picture(environment: Environment, trajectories: Trajectories, i: int) -> str:
    """Trajectory ``i`` as its environment pictures it (``Environment.render_trajectory``)."""
    n = int(trajectories.lengths[i])
    return environment.render_trajectory(trajectories.observations[i, : n + 1], trajectories.actions[i, :n])


class HumanWeb(Labeller):
    """Asks a person on a local page: both trajectories side by side, each pictured by its
    environment (``Environment.render_trajectory``), the strategy's reason for the pair when it
    gives one, buttons and keys first (1), second (2), equal (=), skip (s), undo (u), and
    "query k of N".

    answers, environment, budget: as :class:`~pbrl_bench_plugins.labellers.human.HumanTerminal`
    (given by ``pbrl-bench elicit``). announce: called once with the page's URL (default: print).
    """

    interactive = True

    def __init__(self, answers: str | Path | None = None, environment: Environment | None = None,
                 budget: int | None = None, announce: Callable[[str], None] | None = None):
        self.log = None if answers is None else AnswerLog(answers)
        self.environment = environment
        self.budget = budget
        self.announce = announce or (lambda url: print(f"answer the queries at {url}", flush=True))
        self.token = secrets.token_urlsafe(16)
        self.url: str | None = None
        self._changed = threading.Condition()
        self._batch: list[dict[str, Any]] = []  # the queries of the current batch still open to answer
        self._keys: list[str] = []
        self._given: list[float] = []  # answers given on the page to this batch, in order
        self._server: Any = None

    # ------------------------------------------------------------------ the trial's side

    def answer(self, queries: Queries, rng: np.random.Generator) -> np.ndarray:
        """-> (N,) the person's labels (replayed from ``answers`` where on file); blocks until given."""
        if self.log is None or self.environment is None:
            raise PbrlBenchError("labeller human needs a person: run it with pbrl-bench elicit")
        environment = self.environment
        labels = np.full(len(queries), SKIP)
        keys = [query_key(queries, i) for i in range(len(queries))]
        start = 0
        while start < len(queries):
            replayed = self.log.replay(keys[start])
            if replayed is None:
                break
            labels[start], start = replayed, start + 1
        if start == len(queries):
            return labels
        self._serve()
        pairs = queries.pairs
        with self._changed:
            self._batch = [{"first": picture(environment, pairs.first, i),
                            "second": picture(environment, pairs.second, i),
                            "reasons": {name: float(scores[i]) for name, scores in pairs.reasons.items()}}
                           for i in range(start, len(queries))]
            self._keys, self._given = keys[start:], []
            self._changed.notify_all()
            while len(self._given) < len(self._batch):
                self._changed.wait()
            labels[start:] = self._given
            self._batch, self._keys, self._given = [], [], []
        return labels

    def close(self) -> None:
        """Stop the server (the trial is over)."""
        if self._server is not None:
            self._server.should_exit = True

    # ------------------------------------------------------------------ the page's side

    def state(self) -> dict[str, Any]:
        """What the page shows: the open query (or none), "k of N", whether undo is possible."""
        assert self.log is not None
        with self._changed:
            open_ = len(self._given) < len(self._batch)
            return {"query": self.log.asked + 1 if open_ else None, "budget": self.budget,
                    "pair": self._batch[len(self._given)] if open_ else None, "can_undo": bool(self._given)}

    def give(self, answer: str) -> dict[str, Any]:
        """Record ``answer`` (a key ``1 2 = s u`` or a name ``first second equal skip undo``)."""
        assert self.log is not None
        with self._changed:
            name = KEY_NAMES.get(answer, answer)
            if name == "undo":
                if not self._given:
                    raise ValueError("nothing to undo in this batch")
                self._given.pop()
                self.log.undo()
            elif name in LABELS:
                if len(self._given) >= len(self._batch):
                    raise ValueError("no query is open")
                self.log.record(self._keys[len(self._given)], LABELS[name])
                self._given.append(LABELS[name])
            else:
                raise ValueError(f"answer must be one of first, second, equal, skip, undo, got {answer!r}")
            self._changed.notify_all()
        return self.state()

    def _serve(self) -> None:
        """Start the page's server on 127.0.0.1 (once), and announce its URL."""
        if self._server is not None:
            return
        try:
            import uvicorn
            from fastapi import FastAPI, HTTPException, Request
            from fastapi.responses import HTMLResponse
        except ImportError:
            raise PbrlBenchError("labeller human needs fastapi and uvicorn, the project's human extra: "
                                 "pip install 'pbrl-bench[human]'") from None
        app = FastAPI(docs_url=None, redoc_url=None, openapi_url=None)

        @app.middleware("http")
        async def require_token(request: Request, call_next: Any) -> Any:
            if not secrets.compare_digest(request.query_params.get("token", ""), self.token):
                from fastapi.responses import PlainTextResponse

                return PlainTextResponse("a valid token is required", status_code=403)
            return await call_next(request)

        @app.get("/", response_class=HTMLResponse)
        def page() -> str:
            return PAGE.read_text()

        @app.get("/state")
        def get_state() -> dict[str, Any]:
            return self.state()

        @app.post("/answer/{answer}")
        def post_answer(answer: str) -> dict[str, Any]:
            try:
                return self.give(answer)
            except ValueError as exc:
                raise HTTPException(status_code=409, detail=str(exc)) from None

        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", 0))
        self._server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
        threading.Thread(target=self._server.run, kwargs={"sockets": [sock]}, daemon=True).start()
        self.url = f"http://127.0.0.1:{sock.getsockname()[1]}/?token={self.token}"
        self.announce(self.url)
