"""The board of readings: which verdicts a reading other than the default flips."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench.experiment.readings import parse
from pbrl_bench.report import readings_board


def board(*verdicts: tuple[str, str, str]) -> pd.DataFrame:
    """A scoreboard of (claim, labeller, verdict) rows on one measure."""
    return pd.DataFrame([{"section": "Table 2", "claim": c, "measure": "np_to_eps", "labeller": lab,
                          "verdict": v, "reason": f"reason of {c} {v}"} for c, lab, v in verdicts])


def test_flips_name_the_verdicts_a_reading_changes_and_leave_out_what_it_did_not_run():
    default = board(("A", "bt", "not"), ("B", "bt", "reproduced"), ("C", "bt", "inconclusive"))
    variants = {"oracle_cut=feasible": board(("A", "bt", "reproduced"), ("B", "bt", "reproduced"),
                                             ("C", "bt", "not run")),
                "reward=decision-state": board(("B", "bt", "partly"))}
    flipped = readings_board.flips(default, variants)
    assert list(zip(flipped["reading"], flipped["claim"], flipped["default"], flipped["under the reading"])) == [
        ("oracle_cut=feasible", "A", "not", "reproduced"), ("reward=decision-state", "B", "reproduced", "partly")]
    assert flipped["reason under the reading"].tolist() == ["reason of A reproduced", "reason of B partly"]
    assert readings_board.dependence(default, variants).tolist() == [
        "depends on: oracle_cut=feasible", "depends on: reward=decision-state", "no other reading run"]
    text = readings_board.to_markdown(flipped, list(variants))
    assert "2 verdicts flipped: `oracle_cut=feasible` flips 1; `reward=decision-state` flips 1." in text


def test_a_variant_s_readings_are_read_off_its_curves():
    curves = pd.DataFrame({"env": ["star-mdp", "gridworld", "star-mdp"],
                           "readings": ["oracle_cut=feasible, reward=state-entered", "oracle_cut=feasible",
                                        "oracle_cut=feasible, reward=state-entered"]})
    assert readings_board.overrides(curves) == {"oracle_cut": "feasible"}
    assert readings_board.overrides(curves.assign(readings="oracle_cut=true-end, reward=decision-state")) == {
        "reward": "decision-state"}


def test_a_variant_s_termination_is_read_as_a_reading():
    """``run --termination absorb`` and ``--learner`` are named like readings; the defaults are not."""
    curves = pd.DataFrame({"env": ["sepsis", "sepsis"], "termination": ["absorb", "absorb"],
                           "learner": ["tabular-dp"] * 2,
                           "readings": ["oracle_cut=true-end, reward=discharge"] * 2})
    assert readings_board.overrides(curves) == {"termination": "absorb"}
    assert readings_board.overrides(curves.assign(termination="end")) == {}
    assert readings_board.overrides(curves.assign(readings="reward=survival", learner="sb3-ppo")) == {
        "learner": "sb3-ppo", "reward": "survival", "termination": "absorb"}


def test_a_termination_variant_is_sorted_into_the_suite_run_with_it():
    """The ids the board sorts a ``termination=absorb`` folder by are those ``run --termination
    absorb`` gives the suite's trials, and differ from the default's."""
    from pbrl_bench.experiment.suite import expand, get_suite
    from pbrl_bench.run.cli import _suite_trials

    absorbed = _suite_trials("paper-sepsis", {"termination": "absorb", "reward": "survival"})
    both = expand(get_suite("paper-sepsis"), readings={"reward": "survival"}, settings={"termination": "absorb"})
    assert absorbed == {t.trial_id for t in both}
    assert absorbed.isdisjoint(_suite_trials("paper-sepsis"))
    assert {(t.termination, t.readings["reward"]) for t in both} == {("absorb", "survival")}
    ppo = expand(get_suite("paper-sepsis"), settings={"learner": "sb3-ppo"})
    assert {(t.learner, str(t.learner_params)) for t in ppo} == {("sb3-ppo", "{}")}


def test_curves_written_before_a_reading_was_named_ran_under_its_value_from_then():
    from pbrl_bench.run.archive import with_recorded_readings

    curves = pd.DataFrame({"env": ["star-mdp", "star-mdp", "star-mdp", "gridworld", "gridworld"],
                           "strategy": ["sim-oprl", "pbop", "oprl-uniform", "sim-oprl", "sim-oprl"],
                           "readings": [None, None, None, "oracle_cut=true-end",
                                        "horizon=H+1, oracle_cut=true-end, selection=per-query"]})
    filled = with_recorded_readings(curves)["readings"].tolist()
    assert filled == [f"{r}, u_T_unseen=max" for r in (  # every archive ran u_T_unseen=max
        "horizon=H+1, oracle_cut=feasible, reward=decision-state, selection=per-batch",
        # PbOP's queries are true-environment rollouts, OPRL's recorded episodes: never cut
        "horizon=H+1, oracle_cut=true-end, reward=decision-state, selection=per-batch",
        "horizon=H+1, oracle_cut=true-end, reward=decision-state, selection=per-query",
        "horizon=H, oracle_cut=true-end, selection=per-query",
        "horizon=H+1, oracle_cut=true-end, selection=per-query")]
    assert readings_board.overrides(with_recorded_readings(curves.drop(columns="readings"))) == {
        "horizon": "H", "oracle_cut": "feasible", "reward": "decision-state", "selection": "per-batch"}


def test_a_folder_of_the_defaults_is_refused_as_a_reading(tmp_path, capsys):
    from pbrl_bench.run import cli

    run = tmp_path / "run"
    run.mkdir()
    pd.DataFrame([{"env": "star-mdp", "dataset": "paper", "strategy": "s", "labeller": "l",
                   "learner": "tabular-dp", "seed": 0, "n_prefs": 0, "score": 0.0, "trial_id": "t",
                   "readings": "oracle_cut=true-end, reward=state-entered, selection=per-query"}]
                 ).to_csv(run / "curves.csv", index=False)
    status = cli.main(["leaderboard", str(run), "--claims", "leaderboards/paper-claims.yaml",
                       "--readings", str(run)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1
    assert "its curves name no reading other than the defaults" in err[0]


@pytest.mark.parametrize("text", ["", "no-equals"])
def test_parse_ignores_what_is_not_a_reading(text):
    assert parse(text) == {}


def test_an_archived_trial_is_matched_by_the_readings_it_ran_under(tmp_path):
    """A finished trial whose curve names no readings (written before they were named) gets the
    id of a trial run under the harness's readings of then, not the id of today's defaults."""
    import yaml

    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.run.cli import _current_ids
    from pbrl_bench.run.runner import FINISHED

    sim = TrialConfig(env="gridworld", strategy="sim-oprl", budget=10, seed=0)
    oprl = TrialConfig(env="gridworld", strategy="oprl-uniform", budget=10, seed=0)
    for name, config, readings in (("old", sim, None), ("old-oprl", oprl, None),
                                   ("new", sim, "horizon=H+1, oracle_cut=true-end, selection=per-query")):
        trial = tmp_path / name / FINISHED / f"trial-{name}"
        trial.mkdir(parents=True)
        (trial / "config.yaml").write_text(yaml.safe_dump(config.to_dict()))
        row = {"n_prefs": [0], "score": [0.0], **({"readings": [readings]} if readings else {})}
        pd.DataFrame(row).to_csv(trial / "curve.csv", index=False)
    ids = _current_ids([tmp_path / "old", tmp_path / "old-oprl", tmp_path / "new"])
    then = {"horizon": "H", "oracle_cut": "feasible", "selection": "per-batch"}
    assert ids["trial-old"] == TrialConfig(**{**sim.to_dict(), "readings": then}).trial_id
    assert ids["trial-old-oprl"] == TrialConfig(**{**oprl.to_dict(), "readings": {"horizon": "H"}}).trial_id
    assert ids["trial-new"] == sim.trial_id


def test_an_archived_trial_keeps_a_setting_whose_default_changed_since(tmp_path):
    """A config that left λ_T to the environment's default, with a curve recording a λ_T that is
    not today's default, gets the id of a trial naming that λ_T; one recording today's, its own."""
    import yaml

    from pbrl_bench.api import registry
    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.experiment.defaults import resolve
    from pbrl_bench.run.cli import _current_ids
    from pbrl_bench.run.runner import FINISHED

    config = TrialConfig(env="star-mdp", strategy="sim-oprl", budget=10, seed=0)
    today = resolve(config, registry.environment("star-mdp")).lambda_T
    readings = "horizon=H+1, oracle_cut=true-end, reward=state-entered, selection=per-query"
    for name, lam in (("then", today + 0.25), ("now", today)):
        trial = tmp_path / FINISHED / f"trial-{name}"
        trial.mkdir(parents=True)
        (trial / "config.yaml").write_text(yaml.safe_dump(config.to_dict()))
        pd.DataFrame({"n_prefs": [0], "lambda_T": [lam], "readings": [readings]}).to_csv(trial / "curve.csv",
                                                                                       index=False)
    ids = _current_ids([tmp_path])
    assert ids["trial-then"] == TrialConfig(**{**config.to_dict(), "lambda_T": today + 0.25}).trial_id
    assert ids["trial-now"] == config.trial_id


def test_one_id_in_two_folders_is_renamed_by_the_code_each_ran_under(tmp_path):
    """A rerun of today's defaults and an archive from before the horizon was named can hold the
    same trial id (the config did not change, the code did): each folder's trials take the id its
    own records give them, so the rerun keeps the suite's id and the archive's names its reading."""
    import yaml

    from pbrl_bench.experiment.config import TrialConfig
    from pbrl_bench.run.cli import _folders_curves
    from pbrl_bench.run.runner import DONE, FINISHED

    oprl = TrialConfig(env="gridworld", strategy="oprl-uniform", budget=10, seed=0)
    for name, readings in (("rerun", "horizon=H+1, oracle_cut=true-end, selection=per-query"),
                           ("archive", "oracle_cut=true-end, selection=per-query")):
        trial = tmp_path / name / FINISHED / oprl.trial_id
        trial.mkdir(parents=True)
        (trial / "config.yaml").write_text(yaml.safe_dump(oprl.to_dict()))
        (trial / DONE).write_text("")
        curve = {"env": ["gridworld"], "strategy": ["oprl-uniform"], "n_prefs": [0], "readings": [readings]}
        pd.DataFrame(curve).to_csv(trial / "curve.csv", index=False)
    rerun, archive = _folders_curves([tmp_path / "rerun", tmp_path / "archive"], [], [], True)
    assert set(rerun["trial_id"]) == {oprl.trial_id}
    assert set(archive["trial_id"]) == {TrialConfig(**{**oprl.to_dict(), "readings": {"horizon": "H"}}).trial_id}


def test_one_reading_run_on_two_environments_in_two_folders_is_one_board(tmp_path):
    """Each folder alone flips a claim of its own environment; passed together they are one
    reading, and both flips stay on its board (the second folder used to replace the first)."""
    import yaml

    from pbrl_bench.run import cli

    everything = yaml.safe_load(Path("leaderboards/paper-claims.yaml").read_text())
    wanted = {"Star MDP: PbOP (online) needs no more N_p than Sim-OPRL",
              "Gridworld: PbOP (online) needs fewer N_p than every offline method"}
    claims = tmp_path / "claims.yaml"
    claims.write_text(yaml.safe_dump({"epsilon": 20, "claims": [
        {**c, "measure": ["np_to_offline"]} for c in everything["claims"] if c["claim"] in wanted]}))
    status = cli.main(["leaderboard", "results/paper-tabular-gridworld", "results/paper-tabular",
                       "--epsilon", "20", "--claims", str(claims),
                       "--readings", "results/readings-star-mdp-u_T_unseen-disagreement",
                       "--readings", "results/readings-gridworld-u_T_unseen-disagreement",
                       "--out", str(tmp_path / "paper")])
    assert status == 0
    flipped = pd.read_csv(tmp_path / "readings.csv")
    assert set(flipped["reading"]) == {"u_T_unseen=disagreement"}
    assert {claim.split(":")[0] for claim in flipped["claim"]} == {"Star MDP", "Gridworld"}
