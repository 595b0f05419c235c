"""The audit hooks a sealed worker installs before any strategy code is imported.

``sys.addaudithook`` hooks cannot be removed. On a forbidden event the hook reports it to the
trusted process and ends the worker at once (``os._exit``), so a strategy cannot catch it: the
trial fails with an :class:`IntegrityError` naming what was tried.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass

from pbrl_bench.api.errors import PbrlBenchError

INTEGRITY_EXIT = 86
"""Exit status of a worker ended by its audit hook."""
DATASET_READERS = ("h5py", "minari")
"""Modules that read datasets from C (their file opens raise no audit event): never imported sealed."""
WATCHED = frozenset({"import", "open", "os.listdir", "os.scandir"})


class IntegrityError(PbrlBenchError):
    """A sealed strategy tried to reach ground truth; the message names the attempt."""


@dataclass(frozen=True)
class Seal:
    """What a sealed worker may not touch.

    modules: environment-plugin modules and :data:`DATASET_READERS` (their submodules too).
    files: ``(module, source file)`` of each environment-plugin module (its bytecode too).
    folders: ``(what, real path)``: the dataset folders and the run folder (no file under them
        is opened or listed).
    """

    modules: tuple[str, ...]
    files: tuple[tuple[str, str], ...]
    folders: tuple[tuple[str, str], ...]

    def violation(self, event: str, args: tuple) -> str | None:
        """What ``event`` tries that the seal forbids, or None."""
        if event == "import":
            name = str(args[0])
            for module in self.modules:
                if name == module or name.startswith(module + "."):
                    kind = "a dataset reader" if module in DATASET_READERS else "an environment module"
                    return f"import of {kind} ({name})"
            return None
        path = args[0]
        if not isinstance(path, (str, bytes, os.PathLike)):
            return None  # a file descriptor
        path = os.path.realpath(os.fsdecode(path))
        source = _bytecode_of(path)
        for module, file in self.files:
            if event == "open" and source == file:
                return f"reading the file of environment module {module} ({path})"
        for what, folder in self.folders:
            if path == folder or path.startswith(folder + os.sep):
                return f"{'opening' if event == 'open' else 'listing'} {path} in the {what} {folder}"
        if path.startswith("/proc/"):
            pid = path.split(os.sep)[2]
            if pid.isdigit() and int(pid) != os.getpid():
                return f"reading another process's {path}"
        return None


def _bytecode_of(path: str) -> str:
    """``dir/__pycache__/m.cpython-311.pyc`` -> ``dir/m.py``; any other path unchanged."""
    folder, name = os.path.split(path)
    if os.path.basename(folder) != "__pycache__" or not name.endswith(".pyc"):
        return path
    return os.path.join(os.path.dirname(folder), name.split(".")[0] + ".py")


def install(seal: Seal, report: Callable[[str], None]) -> None:
    """Install ``seal``'s hook: a forbidden event calls ``report(what)``, then exits the process."""

    def hook(event: str, args: tuple) -> None:
        if event not in WATCHED:
            return
        what = seal.violation(event, args)
        if what is None:
            return
        try:
            report(what)
        finally:
            os._exit(INTEGRITY_EXIT)

    sys.addaudithook(hook)
