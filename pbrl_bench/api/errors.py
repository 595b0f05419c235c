"""Errors the harness raises for bad input; each renders as one line."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class PbrlBenchError(Exception):
    """Bad input from a user or a plugin; the CLI prints it on one line and exits 2."""


class UnknownNameError(PbrlBenchError, KeyError):
    """A plugin name that no installed plugin provides."""

    def __init__(self, kind: str, name: str, known: Iterable[str]):
        known = sorted(known)
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.5)
        hint = f" (did you mean: {', '.join(close)}?)" if close else ""
        message = f"unknown {kind} {name!r}{hint}; known: {', '.join(known) or 'none'}"
        super().__init__(message)
        self.kind, self.name, self.known, self.close = kind, name, known, close

    def __str__(self) -> str:
        return str(self.args[0])


class DuplicatePluginError(PbrlBenchError):
    """Two distributions register the same name for one plugin kind."""


class BudgetExceededError(PbrlBenchError):
    """A strategy asked the oracle for more labels than the budget allows."""


class SuiteError(PbrlBenchError):
    """A suite file that does not parse or names a bad field."""
