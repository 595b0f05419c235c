"""The resource guard: a run whose estimated memory exceeds what the machine has available is
refused before it starts, in one line naming the figures; ``--force`` runs it anyway."""

from __future__ import annotations

import pytest

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.run import cli, resources, runner

SHORT = ["run", "--suite", "smoke", "--env", "star-mdp", "--strategy", "oprl-uniform", "--seeds", "1",
         "--budget", "4", "--workers", "1"]


UNMEASURED: set[str] = set()
"""First-party environments without a figure yet (the guard counts ``UNDECLARED_TRIAL_MB`` for
them): none since HalfCheetah's was measured in the ``paper`` run."""


def test_every_first_party_environment_that_runs_declares_its_figure():
    for name, env in pbrl_bench.environments().items():
        if env.__class__.__module__.startswith("pbrl_bench_plugins") and name not in UNMEASURED:
            assert isinstance(env.trial_memory_mb, int) and env.trial_memory_mb > 0, name
        elif name in UNMEASURED:
            assert env.trial_memory_mb is None, f"{name} is measured now: remove it from UNMEASURED"


def test_the_estimate_is_ray_plus_the_largest_trials_that_run_at_once(monkeypatch):
    trials = [TrialConfig(env=env, strategy="oprl-uniform", budget=4, seed=seed)
              for env in ("star-mdp", "sepsis") for seed in range(3)]
    sepsis, star = resources.trial_mb("sepsis"), resources.trial_mb("star-mdp")
    assert sepsis > star
    needed = resources.RAY_MB + 2 * sepsis  # two at a time: the two largest
    monkeypatch.setattr(resources, "available_mb", lambda: needed)
    resources.check_memory(trials, workers=2)
    monkeypatch.setattr(resources, "available_mb", lambda: needed - 1)
    with pytest.raises(PbrlBenchError) as refused:
        resources.check_memory(trials, workers=2)
    message = str(refused.value)
    assert "\n" not in message and f"about {needed} MiB" in message
    assert f"2 × sepsis ({sepsis} MiB each)" in message
    monkeypatch.setattr(resources, "available_mb", lambda: resources.RAY_MB + 3 * (sepsis + star) - 1)
    with pytest.raises(PbrlBenchError, match=f"3 × sepsis .*, 3 × star-mdp \\({star} MiB each\\)"):
        resources.check_memory(trials, workers=100)  # never more at once than there are trials


def test_a_run_beyond_this_machine_is_refused_in_one_line_and_writes_nothing(run_cli, tmp_path):
    out, blocked = tmp_path / "run", tmp_path / "a-file"
    blocked.write_text("")  # were the run not refused, its first dataset build would fail at once
    result = run_cli("run", "--suite", "smoke", "--env", "star-mdp", "--seeds", "1000", "--workers", "1000",
                     "--output", out, env={"PBRL_BENCH_DATA": str(blocked / "data")})
    assert result.returncode == 2
    assert result.stderr.splitlines() == [result.stderr.strip()] and "Traceback" not in result.stderr
    assert f"1000 × star-mdp ({resources.trial_mb('star-mdp')} MiB each)" in result.stderr
    assert "--force" in result.stderr and not out.exists()


class Started(Exception):
    """Raised in place of the Ray run: the run got past every check."""


def test_force_runs_a_suite_the_guard_refuses(monkeypatch, tmp_path, capsys):
    def start(*args, **kwargs):
        raise Started

    monkeypatch.setattr(resources, "available_mb", lambda: 100.0)  # a machine with 100 MiB to spare
    monkeypatch.setattr(runner, "prepare_datasets", lambda trials, output=None, workers=1: 0.0)
    monkeypatch.setattr(runner, "run_trials", start)
    out = tmp_path / "run"
    assert cli.main([*SHORT, "--output", str(out)]) == 2
    assert "100 MiB is available" in capsys.readouterr().err and not out.exists()
    with pytest.raises(Started):
        cli.main([*SHORT, "--output", str(out), "--force"])
