"""A person answering queries in a terminal (``human-terminal``); every answer is kept on file.

Run through ``pbrl-bench elicit``, which hands the labeller the run folder's
``answers.jsonl`` and the trial's environment (to show its states with). A trial is deterministic given its
config and its labels, so a rerun asks the same queries in the same order: the answers
on file are replayed (each checked against the trajectories it answered) and only the
rest are asked.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from pbrl_bench import (
    EQUAL,
    FIRST,
    SECOND,
    SKIP,
    Environment,
    Labeller,
    PbrlBenchError,
    PreferencePairs,
    Queries,
    Trajectories,
    answer_names,
)

KEYS = {"1": FIRST, "2": SECOND, "=": EQUAL, "s": SKIP}
"""What a person types: first (1), second (2), equal (=), skip (s); ``u`` undoes."""
LABELS = {"first": FIRST, "second": SECOND, "equal": EQUAL, "skip": SKIP}
KEY_NAMES = {"1": "first", "2": "second", "=": "equal", "s": "skip", "u": "undo"}


def query_key(queries: Queries, i: int) -> str:
    """A short hash of query ``i``'s two trajectories (observations and actions as scored)."""
    parts = []
    for batch in (queries.pairs.first, queries.pairs.second):
        n = int(batch.lengths[i])
        parts.append([np.asarray(batch.observations[i, : n + 1]).tolist(),
                      np.asarray(batch.actions[i, :n]).tolist()])
    return hashlib.sha1(json.dumps(parts).encode()).hexdigest()[:16]


class AnswerLog:
    """``answers.jsonl``: one line per answered query (``query`` 1-based, ``key``, ``answer``),
    written and flushed to disk as each answer is given."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.entries: list[dict[str, Any]] = []
        if self.path.exists():
            self.entries = [json.loads(line) for line in self.path.read_text().splitlines() if line.strip()]
        self.asked = 0  # queries of this run so far, replayed or answered

    def replay(self, key: str) -> float | None:
        """The answer on file for the next query, or ``None`` when it has none yet."""
        if self.asked >= len(self.entries):
            return None
        entry = self.entries[self.asked]
        if entry["key"] != key:
            raise PbrlBenchError(f"{self.path}: answer {self.asked + 1} was given to other trajectories than this "
                                 "run asks; resume with the same --env, --strategy, --seed and --budget")
        self.asked += 1
        return LABELS[entry["answer"]]

    def record(self, key: str, label: float) -> None:
        self.asked += 1
        entry = {"query": self.asked, "key": key, "answer": answer_names(np.array([label]))[0]}
        self.entries.append(entry)
        self._write()

    def undo(self) -> None:
        """Forget the last answer (on file too)."""
        self.entries.pop()
        self.asked -= 1
        self._write()

    def _write(self) -> None:
        tmp = self.path.with_suffix(".tmp")
        with open(tmp, "w") as fh:
            fh.writelines(json.dumps(e) + "\n" for e in self.entries)
            fh.flush()
            os.fsync(fh.fileno())
        tmp.replace(self.path)


def render(trajectories: Trajectories, i: int, describe: Callable[[Any], str]) -> list[str]:
    """Trajectory ``i`` as lines: each step's state (``describe``) and the action taken there."""
    n = int(trajectories.lengths[i])
    lines = []
    for t in range(n + 1):
        state = describe(trajectories.observations[i, t])
        action = f" -> action {np.asarray(trajectories.actions[i, t]).tolist()}" if t < n else " (end)"
        lines.append(f"{t:>3}  {state}{action}")
    return lines


def reason_line(pairs: PreferencePairs, i: int) -> str:
    """The strategy's reason for pair ``i`` (``PreferencePairs.reasons``), e.g. ``u_P = 0.231``."""
    reasons = ", ".join(f"{name} = {float(scores[i]):.3g}" for name, scores in pairs.reasons.items())
    return f"the strategy's reason for this pair: {reasons}" if reasons else "the strategy gives no reason"


class HumanTerminal(Labeller):
    """Asks a person in a terminal: both trajectories side by side, one key per answer.

    answers: the ``answers.jsonl`` to keep (and replay) answers in; environment: the trial's
    environment, whose ``describe`` renders each state; budget: shown as "query k of N". Given
    by ``pbrl-bench elicit``; ``stdin``/``stdout`` default to the process's.
    """

    interactive = True

    def __init__(self, answers: str | Path | None = None, environment: Environment | None = None,
                 budget: int | None = None, stdin: TextIO | None = None, stdout: TextIO | None = None):
        self.log = None if answers is None else AnswerLog(answers)
        self.environment = environment
        self.budget, self.stdin, self.stdout = budget, stdin, stdout

    def answer(self, queries: Queries, rng: np.random.Generator) -> np.ndarray:
        """-> (N,) the person's labels of ``queries`` (replayed from ``answers`` where on file)."""
        if self.log is None or self.environment is None:
            raise PbrlBenchError("labeller human-terminal needs a person: run it with pbrl-bench elicit")
        describe = self.environment.describe
        stdin, out = self.stdin or sys.stdin, self.stdout or sys.stdout
        labels = np.full(len(queries), SKIP)
        keys = [query_key(queries, i) for i in range(len(queries))]
        i, first_asked = 0, None
        while i < len(queries):
            replayed = self.log.replay(keys[i]) if first_asked is None else None
            if replayed is not None:
                labels[i], i = replayed, i + 1
                continue
            first_asked = i if first_asked is None else first_asked
            total = f" of {self.budget}" if self.budget else ""
            left = render(queries.pairs.first, i, describe)
            right = render(queries.pairs.second, i, describe)
            width = max(len(line) for line in left + ["first"]) + 4
            rows = [f"{'first (1)':<{width}}second (2)"] + [
                f"{a:<{width}}{b}" for a, b in zip(left + [""] * len(right), right + [""] * len(left))
                if a or b]
            out.write(f"\nquery {self.log.asked + 1}{total}; {reason_line(queries.pairs, i)}\n"
                      + "\n".join(rows) + "\n")
            while True:
                out.write("answer: 1 first, 2 second, = equal, s skip, u undo > ")
                out.flush()
                line = stdin.readline()
                if not line:
                    raise PbrlBenchError(f"no answer to query {self.log.asked + 1}: the input closed; "
                                         "rerun with --resume to go on from there")
                key = line.strip().lower()
                if key in KEYS:
                    labels[i] = KEYS[key]
                    self.log.record(keys[i], labels[i])
                    i += 1
                    break
                if key == "u" and i > first_asked:
                    self.log.undo()
                    i -= 1
                    break
                out.write("undo reaches back only to this batch's first answer\n" if key == "u"
                          else f"unknown answer {key!r}\n")
        return labels
