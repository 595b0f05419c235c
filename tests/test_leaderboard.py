"""Aggregation of curves into leaderboards and plots, on hand-made curves."""

from __future__ import annotations

import pandas as pd
import pytest

from pbrl_bench.report import leaderboard
from pbrl_bench.run.cli import main


def _curve(strategy: str, seed: int, scores: list[float], online: bool = False) -> pd.DataFrame:
    return pd.DataFrame({
        "env": "star-mdp", "dataset": "paper", "strategy": strategy, "labeller": "bradley-terry",
        "learner": "tabular-dp", "seed": seed, "online": online,
        "n_prefs": [4 * i for i in range(len(scores))], "score": scores,
        "value": scores, "stderr": 0.0,
    })


def _refs(seed: int, offline: float) -> pd.DataFrame:
    rows = [("pi-star", 100.0), ("pi-star-offline", offline), ("random", 0.0)]
    return pd.concat([_curve(name, seed, [score]) for name, score in rows])


@pytest.fixture
def curves() -> pd.DataFrame:
    return pd.concat([
        _curve("a", 0, [0, 85, 10, 90, 95]),   # first reaches 80 at 4, stays from 12
        _curve("a", 1, [0, 0, 81, 82, 83]),    # 8 and 8
        _curve("b", 0, [0, 10, 20, 30, 40]),   # never
        _curve("b", 1, [0, 90, 90, 90, 90]),   # 4: only 1 of 2 seeds -> ✗
        _curve("c", 0, [0, 0, 0, 0, 100], online=True),
        _curve("c", 1, [0, 0, 0, 100, 100], online=True),
        _refs(0, 50.0), _refs(1, 50.0),
    ], ignore_index=True)


def test_per_seed_targets(curves):
    seeds = leaderboard.per_seed(curves, epsilon=20, budgets=(8,)).set_index(["strategy", "seed"])
    assert seeds.loc[("a", 0), "np_to_eps"] == 4 and seeds.loc[("a", 0), "np_to_stay"] == 12
    assert seeds.loc[("a", 1), "np_to_eps"] == 8 and seeds.loc[("a", 1), "np_to_stay"] == 8
    assert pd.isna(seeds.loc[("b", 0), "np_to_eps"]) and pd.isna(seeds.loc[("b", 0), "np_to_stay"])
    assert seeds.loc[("b", 0), "np_to_offline"] == 12  # score 30 is within 20 of 50
    assert seeds.loc[("a", 0), "score@8"] == 10 and seeds.loc[("c", 1), "final_score"] == 100


def test_summary_cells(curves):
    table = leaderboard.summary(curves, epsilon=20).set_index("strategy")
    assert table.loc["a", "np_to_eps"] == "6 ± 4 (2/2)"  # mean 6, 1.96·sd/√2 = 3.92
    assert table.loc["b", "np_to_eps"] == "✗ (1/2)"
    assert bool(table.loc["c", "online"]) and table.loc["c", "np_to_eps"] == "14 ± 4 (2/2)"
    assert table.loc["pi-star-offline", "final_score"] == "50.0 ± 0.0"


def test_markdown_lists_online_after_offline_and_references_last(curves):
    text = leaderboard.to_markdown(curves, epsilon=20)
    order = [text.index(f"| {name}") for name in ("a |", "b |", "c *(online)*", "*pi-star* (reference)")]
    assert order == sorted(order)
    assert "ε_T = 50.0" in text


def test_leaderboard_command_writes_files(curves, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    curves.to_csv(run / "curves.csv", index=False)
    out = tmp_path / "boards" / "demo"
    assert main(["leaderboard", str(run), "--budgets", "8", "--out", str(out)]) == 0
    assert "| a |" in capsys.readouterr().out
    assert (tmp_path / "boards" / "demo.md").read_text().count("![") == 2  # the curves, the profiles
    assert "## Aggregates across tasks" in (tmp_path / "boards" / "demo.md").read_text()
    assert (tmp_path / "boards" / "demo-profiles.png").stat().st_size > 10_000
    assert set(pd.read_csv(tmp_path / "boards" / "demo-aggregates.csv")["strategy"]) == {"a", "b", "c"}
    assert {"x", "y", "task", "p", "low", "high"} <= set(pd.read_csv(tmp_path / "boards" / "demo-improvement.csv"))
    assert (tmp_path / "boards" / "demo-star-mdp-paper.png").stat().st_size > 10_000
    assert "score@8" in pd.read_csv(tmp_path / "boards" / "demo.csv").columns


def test_a_run_with_only_its_references_finished_has_a_board(tmp_path):
    """An interrupted run whose strategy trials had not finished: the references' rows and plot."""
    run = tmp_path / "run"
    run.mkdir()
    pd.concat([_refs(0, 50.0), _refs(1, 60.0)], ignore_index=True).to_csv(run / "curves.csv", index=False)
    out = tmp_path / "boards" / "refs"
    assert main(["leaderboard", str(run), "--out", str(out)]) == 0
    board = (tmp_path / "boards" / "refs.md").read_text()
    assert "| *pi-star-offline* (reference) | bradley-terry | tabular-dp |  |  |  | 55.0 ± 9.8 |" in board
    assert (tmp_path / "boards" / "refs-star-mdp-paper.png").stat().st_size > 10_000
    assert leaderboard.per_seed(pd.read_csv(run / "curves.csv"), 20.0).empty


def test_leaderboard_of_a_folder_without_curves_is_one_line(tmp_path, capsys):
    assert main(["leaderboard", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no curves.csv" in err[0]


def test_leaderboard_of_an_unfinished_run_uses_its_finished_trials(curves, tmp_path, capsys):
    run = tmp_path / "run"
    for (strategy, seed), curve in curves.groupby(["strategy", "seed"]):
        trial = run / "tune" / f"{strategy}_seed{seed}"
        trial.mkdir(parents=True)
        curve.to_csv(trial / "curve.csv", index=False)
        if strategy != "b":  # b's trials are still running: no DONE marker
            (trial / "DONE").touch()
    out = tmp_path / "boards" / "partial"
    assert main(["leaderboard", str(run), "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| a |" in table and "| b |" not in table
    assert "incomplete: 10 of its 12 started trials" in out.with_suffix(".md").read_text()


def test_paired_differences_are_per_seed_with_bootstrap_cis(curves):
    table = leaderboard.paired(curves, epsilon=20).set_index(["a", "b"])
    ab = table.loc[("a", "b")]
    # N_p to 80: a reaches at 4 and 8; b never (budget 16 counts) and 4 -> differences -12, +4
    assert ab["seeds"] == 2 and ab["np_censored_diff"] == pytest.approx(-4.0)
    assert ab["np_censored_low"] == pytest.approx(-12.0) and ab["np_censored_high"] == pytest.approx(4.0)
    assert not ab["np_censored_significant"]
    # final scores: 95 - 40 = 55 and 83 - 90 = -7
    assert ab["final_score_diff"] == pytest.approx(24.0)


def test_a_consistent_paired_difference_is_significant():
    many = pd.concat([_curve("x", s, [0, 50, 90]) for s in range(8)]
                     + [_curve("y", s, [0, 10, 20 + s]) for s in range(8)], ignore_index=True)
    row = leaderboard.paired(many, epsilon=20).iloc[0]
    assert row["final_score_significant"] and row["final_score_low"] > 0
    assert row["np_censored_diff"] == pytest.approx(8 - 8)  # x reaches 80 at 8; y never: its budget, 8
    assert "Paired comparisons" in leaderboard.paired_markdown(many, epsilon=20)
    few = leaderboard.paired(many[many["seed"] < 4], epsilon=20).iloc[0]  # as consistent, on 4 seeds
    assert few["final_score_low"] > 0 and not few["final_score_significant"]


def test_a_varied_setting_gets_rows_and_references_of_its_own():
    """A suite varying λ_T (``sensitivity``) gets one row per value, each against the
    ``pi-star-offline`` of its own setting; a board of one setting shows no setting column."""
    def at(lambda_T: float, frame: pd.DataFrame) -> pd.DataFrame:
        return frame.assign(lambda_T=lambda_T, lambda_R=0.1, reward_model="mlp")

    curves = pd.concat([
        at(0.5, _curve("a", 0, [0, 85])), at(0.5, _refs(0, 50.0)),
        at(1.0, _curve("a", 0, [0, 40])), at(1.0, _refs(0, 90.0)),
    ], ignore_index=True)
    seeds = leaderboard.per_seed(curves, epsilon=20).set_index("setting")
    assert seeds.loc["λ_T=0.5", "np_to_offline"] == 4 and pd.isna(seeds.loc["λ_T=1", "np_to_offline"])
    assert "| a | bradley-terry | tabular-dp | λ_T=1 |" in leaderboard.to_markdown(curves, epsilon=20)
    one = curves[curves["lambda_T"] == 0.5]
    assert "λ_T" not in leaderboard.to_markdown(one, epsilon=20)


def _teacher_curves() -> pd.DataFrame:
    """Strategies a and b under labellers 'perfect' (a first) and 'noisy' (b first), 2 seeds."""
    scores = {("a", "perfect"): [0, 90, 95], ("b", "perfect"): [0, 10, 85],
              ("a", "noisy"): [0, 10, 30], ("b", "noisy"): [0, 81, 82]}
    return pd.concat([_curve(s, seed, values).assign(labeller=lab)
                      for (s, lab), values in scores.items() for seed in (0, 1)]
                     + [_refs(0, 50.0), _refs(1, 50.0)], ignore_index=True)


def test_robustness_ranks_strategies_per_labeller():
    table = leaderboard.robustness(_teacher_curves(), epsilon=20).set_index(["labeller", "strategy"])
    assert table.loc[("perfect", "a"), "rank"] == 1 and table.loc[("perfect", "b"), "rank"] == 2
    assert table.loc[("noisy", "b"), "rank"] == 1 and table.loc[("noisy", "a"), "np_to_eps"] == "✗ (0/2)"
    assert table.loc[("noisy", "a"), "np_censored"] == 8  # never reached: its budget
    assert table.loc[("perfect", "b"), "np_to_eps"] == "8 ± 0 (2/2)"
    text = leaderboard.robustness_markdown(_teacher_curves(), epsilon=20, reference="perfect")
    assert "| noisy | b, a | -1.00 |" in text and "| perfect | a, b | +1.00 |" in text
    assert "Kendall τ to `perfect`" in text


def test_one_labeller_has_no_robustness_section(curves):
    assert leaderboard.robustness(curves).empty and leaderboard.robustness_markdown(curves) == ""
    assert "Robustness" not in leaderboard.page(curves)


def test_kendall_tau():
    assert leaderboard.kendall_tau(["a", "b", "c"], ["a", "b", "c"]) == 1.0
    assert leaderboard.kendall_tau(["a", "b", "c"], ["c", "b", "a"]) == -1.0
    assert leaderboard.kendall_tau(["a", "b", "c"], ["b", "a", "c"]) == pytest.approx(1 / 3)


def test_leaderboard_of_several_labellers_draws_panels_and_robustness(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    _teacher_curves().to_csv(run / "curves.csv", index=False)
    out = tmp_path / "boards" / "teach"
    assert main(["leaderboard", str(run), "--reference-labeller", "perfect", "--out", str(out)]) == 0
    assert "Robustness to the labeller" in capsys.readouterr().out
    assert (tmp_path / "boards" / "teach-star-mdp-paper-labellers.png").stat().st_size > 10_000
    assert (tmp_path / "boards" / "teach-star-mdp-paper.png").stat().st_size > 10_000
    assert "--reference-labeller perfect" in out.with_suffix(".md").read_text()
    assert set(pd.read_csv(tmp_path / "boards" / "teach-robustness.csv")["labeller"]) == {"perfect", "noisy"}


def test_kendall_tau_needs_two_strategies_in_common():
    partial = _teacher_curves()
    partial = partial[~((partial["labeller"] == "noisy") & (partial["strategy"] == "b"))]
    text = leaderboard.robustness_markdown(partial, epsilon=20, reference="perfect")
    assert "| noisy | a | – |" in text


def test_runs_under_two_labellers_share_their_references():
    """Two run folders of one suite under different labellers each carry the references of every
    seed; ``N_p`` to within ε of ``pi-star-offline`` still reads one value per seed."""
    curves = pd.concat([
        _curve("a", 0, [0, 40]), _refs(0, 50.0),
        _curve("a", 0, [0, 10]).assign(labeller="deterministic"), _refs(0, 50.0).assign(labeller="deterministic"),
    ], ignore_index=True)
    seeds = leaderboard.per_seed(curves, epsilon=20).set_index("labeller")
    assert seeds.loc["bradley-terry", "np_to_offline"] == 4
    assert pd.isna(seeds.loc["deterministic", "np_to_offline"])


def test_references_meet_strategies_that_ran_under_other_harness_readings():
    """A reference depends on no harness reading: an archive whose Sim-OPRL ran the old oracle cut
    and selection still pairs it with the seed's ``pi-star-offline`` (recorded under the defaults),
    while an environment reading (``reward``) keeps its own references; a strategy with no
    reference of its setting gets ``–``, not a count."""
    def read(frame: pd.DataFrame, readings: str) -> pd.DataFrame:
        return frame.assign(readings=readings)

    curves = pd.concat([
        read(_curve("a", 0, [0, 40]), "oracle_cut=feasible, reward=decision-state, selection=per-batch"),
        read(_refs(0, 50.0), "oracle_cut=true-end, reward=decision-state, selection=per-query"),
        read(_curve("a", 0, [0, 10]), "oracle_cut=feasible, reward=state-entered, selection=per-batch"),
    ], ignore_index=True)
    seeds = leaderboard.per_seed(curves, epsilon=20)
    paired = seeds[seeds["setting"].str.contains("decision-state")]
    alone = seeds[seeds["setting"].str.contains("state-entered")]
    assert paired["np_to_offline"].tolist() == [4] and paired["offline_score"].tolist() == [50]
    assert alone["offline_score"].isna().all()
    table = leaderboard.summary(curves, epsilon=20)
    assert table.loc[table["setting"].str.contains("state-entered") & (table["strategy"] == "a"),
                     "np_to_offline"].tolist() == ["–"]


def test_a_folder_listed_first_replaces_a_later_folders_curves_of_the_same_experiments():
    from pbrl_bench.report.leaderboard import first_folder_wins

    def rows(env, strategy, score, readings, trial, n_prefs=4):
        return {"env": env, "dataset": "paper", "strategy": strategy, "labeller": "l", "learner": "x",
                "lambda_T": 0.5, "lambda_R": 0.1, "reward_model": "mlp", "termination": "end", "seed": 0,
                "n_prefs": n_prefs, "score": score, "readings": readings, "trial_id": trial}

    newer = pd.DataFrame([rows("star-mdp", "sim-oprl", 1.0, "oracle_cut=true-end", "n", 0),
                          rows("star-mdp", "sim-oprl", 1.0, "oracle_cut=true-end", "n")])
    older = pd.DataFrame([rows("star-mdp", "sim-oprl", 9.0, None, "o1"), rows("star-mdp", "pbop", 5.0, None, "o2"),
                          rows("sepsis", "sim-oprl", 7.0, None, "o3"),
                          rows("star-mdp", "sim-oprl", 3.0, None, "o4", 8)])  # another budget: kept
    pooled = first_folder_wins([newer, older])
    assert sorted(zip(pooled["env"], pooled["strategy"], pooled["score"])) == [
        ("sepsis", "sim-oprl", 7.0), ("star-mdp", "pbop", 5.0), ("star-mdp", "sim-oprl", 1.0),
        ("star-mdp", "sim-oprl", 1.0), ("star-mdp", "sim-oprl", 3.0)]  # the newer folder's both rows kept
    assert first_folder_wins([older]).equals(older)
