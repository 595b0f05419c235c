"""Suite plugins: the YAML files beside this module."""

from pathlib import Path

from pbrl_bench import hookimpl


@hookimpl
def pbrl_bench_suites():
    return {path.stem: path for path in sorted(Path(__file__).parent.glob("*.yaml"))}
