"""The ``sealable`` rule of the strategy checks, tried as a new user would: a third-party package
with its environment and its strategy in one module passes every unsealed rule and fails
``sealable`` with the line its sealed trial fails with."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

MODULE = '''
"""A new user's plugins: an environment and a strategy in one module."""
import numpy as np
import pbrl_bench
from pbrl_bench import ElicitationStrategy, PreferencePairs, MDPEnvironment, TabularMDP


class TwoRooms(MDPEnvironment):
    horizon, r_max, feature_dim = 3, 1.0, 2
    gym_id = "newuser/TwoRooms-v0"

    def build_mdp(self):
        P = np.zeros((2, 2, 2))
        P[:, 0, 0] = P[:, 1, 1] = 1.0
        return TabularMDP(P, np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([1.0, 0.0]), 3)

    def behaviour(self, variant):
        return (lambda observations, t, rng: int(rng.integers(2))), 20


class RandomPairs(ElicitationStrategy):
    online = False

    def select(self, context, n_pairs):
        index = context.rng.integers(len(context.offline), size=(n_pairs, 2))
        return PreferencePairs(context.offline.take(index[:, 0]), context.offline.take(index[:, 1]))


@pbrl_bench.hookimpl
def pbrl_bench_environments():
    return {"newuser/two-rooms": TwoRooms}


@pbrl_bench.hookimpl
def pbrl_bench_strategies():
    return {"newuser/random-pairs": RandomPairs}
'''

CHECK = '''
import json, traceback
import pbrl_bench
from pbrl_bench.testing import strategy_checks
from newuser_plugins import RandomPairs

rules = {}
for check in strategy_checks(RandomPairs, budget=4, batch_size=2):
    try:
        check()
        rules[check.rule] = None
    except AssertionError as exc:
        rules[check.rule] = str(exc)
config = {"env": "star-mdp", "strategy": "newuser/random-pairs", "budget": 4, "batch_size": 2}
try:
    pbrl_bench.run_trial(config, sealed=True)
    sealed = None
except Exception as exc:
    sealed = traceback.format_exception_only(exc)[-1].strip()
unsealed = pbrl_bench.run_trial(config)["n_prefs"].tolist()
print(json.dumps({"rules": rules, "sealed": sealed, "unsealed": unsealed}))
'''


def installed(site: Path) -> None:
    """The module as an installed distribution: ``newuser_plugins.py`` and a ``.dist-info`` with its
    ``pbrl_bench`` entry point, as ``pip install --target`` leaves them."""
    (site / "newuser_plugins.py").write_text(MODULE)
    info = site / "newuser_plugins-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: newuser-plugins\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("[pbrl_bench]\nnewuser = newuser_plugins\n")


def test_a_strategy_beside_its_environment_passes_unsealed_and_fails_sealable_with_the_sealed_line(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    installed(site)
    path = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH", "")) if p)
    result = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=600,
                            env={**os.environ, "PYTHONPATH": path}, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    out = json.loads(result.stdout.strip().splitlines()[-1])
    failed = {rule: message for rule, message in out["rules"].items() if message is not None}
    assert set(out["rules"]) > {"sealable"} and set(failed) == {"sealable"}
    assert out["unsealed"] == [0, 2, 4]  # unsealed the strategy runs
    line = failed["sealable"]
    assert line.startswith("pbrl_bench.api.errors.PbrlBenchError: sealed mode: the strategy 'check/RandomPairs' "
                           "is defined in newuser_plugins, which a sealed worker may not import")
    assert "\n" not in line
    # the check's trial runs under the name check/<class>; otherwise the line is the sealed run's own
    assert line.replace("'check/RandomPairs'", "'newuser/random-pairs'") == out["sealed"]
