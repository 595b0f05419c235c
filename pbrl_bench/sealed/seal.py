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

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.datasets import data_dir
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


SIMULATORS = ("mujoco", "minigrid", "gymnasium.envs.mujoco", "gymnasium.envs.box2d", "gymnasium_robotics",
              "dm_control", "shimmy", "d4rl")
"""Libraries that simulate the true dynamics of an environment (HalfCheetah's, MiniGrid's): never
imported, read or listed sealed."""


def _package_folder(module: str) -> str | None:
    """The folder of an installed package (not imported); None when not installed."""
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    locations = list(getattr(spec, "submodule_search_locations", None) or [])
    return os.path.realpath(locations[0]) if locations else None


def _own_packages(modules: list[str]) -> list[str]:
    """The packages (below a top-level one) that hold exactly one of ``modules`` and no other: an
    environment's own (``pbrl_bench_plugins.environments.halfcheetah``, its policies included)."""
    packages = [m.rpartition(".")[0] for m in modules]
    return sorted({p for p in packages if "." in p and packages.count(p) == 1})


def seal_of(env: Environment, run_folder: Path | None) -> Seal:
    """What the trial's worker may not touch: the environment modules and their files (an
    environment's own package whole), the dataset readers and simulators, the dataset folders,
    Ray's temporary folder and ``run_folder``."""
    modules = environment_modules(env)
    files = tuple((module, path) for module in modules if (path := _source(module)))
    folders = [("dataset folder", data_dir()), ("dataset folder", Path.home() / ".minari")]
    if os.environ.get("MINARI_DATASETS_PATH"):
        folders.append(("dataset folder", Path(os.environ["MINARI_DATASETS_PATH"])))
    folders.append(("Ray session folder", Path(os.environ.get("RAY_TMPDIR", "/tmp")) / "ray"))
    for what, names in (("environment package", _own_packages(modules)), ("dataset reader", DATASET_READERS),
                        ("simulator", SIMULATORS)):
        for name in names:
            folder = _package_folder(name)
            if folder:
                folders.append((what, Path(folder)))
                if os.path.isdir(folder + ".libs"):  # auditwheel's vendored C libraries (h5py.libs)
                    folders.append((what, Path(folder + ".libs")))
    if run_folder is not None:
        folders.append(("run folder", run_folder))
    return Seal((*modules, *DATASET_READERS, *SIMULATORS), files,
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
