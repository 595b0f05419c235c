"""What a trial's sealed worker may not touch, and what may be sent to it (trusted process)."""

from __future__ import annotations

import importlib.util
import io
import os
import pickle
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.datasets import data_dir
from pbrl_bench.run import registry
from pbrl_bench.sealed.audit import DATASET_READERS, Seal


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
