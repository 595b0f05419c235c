"""The runner's summary of a run (``collect``) copes with every kind of trial result."""

from __future__ import annotations


def test_a_trial_whose_worker_never_started_is_recorded_as_failed(tmp_path):
    """Ray gives such a trial no config (seen on a loaded machine): the run's summary still
    lists it, failed, instead of the whole collection crashing."""
    from types import SimpleNamespace

    from pbrl_bench.run.runner import collect

    folder = tmp_path / "tune" / "star-mdp_paper_oprl-uniform_teacher~noisy_seed0_abcd1234"
    folder.mkdir(parents=True)
    lost = SimpleNamespace(config=None, path=str(folder), metrics=None,
                           error=RuntimeError("ActorUnschedulableError: worker startup repeatedly failed"))
    curves, trials = collect(tmp_path, [lost])
    assert curves.empty and trials["status"].tolist() == ["failed"]
    assert trials["trial_id"].tolist() == [folder.name] and "worker startup" in trials["error"].iloc[0]


def test_a_trial_the_run_stopped_before_it_ended_is_interrupted_not_failed(tmp_path):
    """Ctrl-C stops Tune: the trials it never ended have no error and no DONE marker."""
    from types import SimpleNamespace

    from pbrl_bench.run.runner import collect

    folder = tmp_path / "tune" / "sepsis_paper_pbop_deterministic_seed1_ea35cb1f"
    folder.mkdir(parents=True)
    stopped = SimpleNamespace(config=None, path=str(folder), metrics=None, error=None)
    curves, trials = collect(tmp_path, [stopped])
    assert curves.empty and trials["status"].tolist() == ["interrupted"] and trials["error"].iloc[0] == ""
