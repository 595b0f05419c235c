"""The scoreboard of the paper's claims (``leaderboard --claims``) on hand-made curves."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench import PbrlBenchError
from pbrl_bench.report.leaderboard import score_auc
from pbrl_bench.report.scoreboard import (
    COUNTS,
    load_claims,
    markers,
    of_trials,
    scoreboard,
    tally,
    to_markdown,
    verdict_table,
    with_block,
)
from pbrl_bench.run import cli

REACH = {"good": [4, 8, 4, 8, 4, 8], "slow": [12, 16, 12, 16, 12, 16], "never": [None] * 6}
"""N_p at which each hand-made strategy's score jumps to 100 per seed (None: it stays at 0)."""
BOARDS = Path(__file__).parents[1] / "leaderboards"


def curves(datasets=("paper",), reach=REACH, budget=20, offline=100.0) -> pd.DataFrame:
    """Checkpoints every 4 preferences up to ``budget``; ``offline``: pi-star-offline's score."""
    rows = []
    for dataset in datasets:
        for seed in range(6):
            for name in ("pi-star", "pi-star-offline", "random"):
                rows.append(dict(env="toy", dataset=dataset, strategy=name, labeller="det", learner="dp",
                                 seed=seed, online=False, n_prefs=0,
                                 score={"random": 0.0, "pi-star-offline": offline}.get(name, 100.0),
                                 trial_id=f"{dataset}_refs_{seed}"))
            for strategy, at in reach.items():
                jump = at[seed] if isinstance(at, list) else at[dataset][seed]
                for n in range(0, budget + 1, 4):
                    rows.append(dict(env="toy", dataset=dataset, strategy=strategy, labeller="det", learner="dp",
                                     seed=seed, online=False, n_prefs=n,
                                     score=100.0 if jump is not None and n >= jump else 0.0,
                                     trial_id=f"{dataset}_{strategy}_{seed}"))
    return pd.DataFrame(rows).assign(lambda_T=1.0, lambda_R=0.1, reward_model="mlp", termination="end",
                                     value=0.0, stderr=0.0)


def claim(**fields):
    return {"claim": "c", "section": "Table 2", "env": "toy", "paper": "p", "page": "x.md", "kind": "ahead",
            **fields}


def test_ahead_claims_are_judged_by_paired_differences():
    claims = {"claims": [claim(pairs=[["good", "slow"], ["good", "never"]]),
                         claim(pairs=[["good", "slow"], ["slow", "good"]]),
                         claim(pairs=[["never", "good"]]),
                         claim(pairs=[["good", "missing"]]),
                         claim(pairs=[["good", "never"]], measure="final_score")]}
    board = scoreboard(curves(), claims)
    assert board["verdict"].tolist() == ["reproduced", "partly", "not", "not run", "reproduced"]
    assert board["measure"].tolist() == ["np_to_eps"] * 4 + ["final_score"]
    assert "good − slow -8 [-8, -8]" in board.loc[0, "reason"] and "2/2 hold" in board.loc[0, "reason"]
    assert "good: 6 ± 2 (6/6 reached)" in board.loc[0, "ours"]
    assert "never: 20 ± 0 (0/6 reached)" in board.loc[0, "ours"]
    assert "good − never +100.0 [+100.0, +100.0]" in board.loc[4, "reason"]
    text = to_markdown(board)
    assert "| `np_to_eps` | det |" in text and "| **reproduced** |" in text
    assert "5 verdicts: 2 reproduced, 1 partly, 1 not, 1 not run." in text


def test_a_comparison_of_fewer_than_five_seeds_is_inconclusive():
    few = curves()
    few = few[few["seed"] < 4]  # four seeds, every one of them with good ahead of slow
    claims = {"claims": [claim(pairs=[["good", "slow"]]), claim(pairs=[["slow", "good"]])]}
    board = scoreboard(few, claims)
    assert board["verdict"].tolist() == ["inconclusive", "inconclusive"]  # whichever way its CI points
    assert board.loc[0, "reason"] == "0/1 hold, 1 inconclusive: good − slow -8 [-8, -8] (inconclusive: 4 seeds, " \
                                     "fewer than 5)"
    assert tally(board) == "2 verdicts: 2 inconclusive."
    five = scoreboard(curves()[lambda c: c["seed"] < 5], claims)
    assert five["verdict"].tolist() == ["reproduced", "not"]


def test_an_unreachable_target_makes_n_p_to_eps_inconclusive():
    data = curves(offline=60.0)  # pi-star-offline 60 < 100 − 20: nothing offline need reach 80
    claims = {"claims": [claim(pairs=[["good", "slow"]], measure=["np_to_eps", "np_to_offline", "final_score"])]}
    board = scoreboard(data, claims)
    assert board["measure"].tolist() == ["np_to_eps", "np_to_offline", "final_score"]
    assert board["verdict"].tolist() == ["inconclusive", "reproduced", "not"]
    assert board.loc[0, "reason"].endswith("(inconclusive: pi-star-offline of paper reaches 60.0 < 100 − ε = 80)")
    assert scoreboard(data, claims, epsilon=40)["verdict"].tolist()[0] == "reproduced"  # 60 ≥ 100 − 40
    # a sweep is inconclusive when either end's target is out of reach
    reach = {"a": {"d1": [16] * 6, "d2": [4] * 6}}
    sweep = curves(("d1", "d2"), reach)
    sweep.loc[(sweep["dataset"] == "d1") & (sweep["strategy"] == "pi-star-offline"), "score"] = 70.0
    trend = claim(kind="trend", strategies=["a"], datasets=["d1", "d2"])
    board = scoreboard(sweep, {"claims": [trend]})
    assert board["verdict"].tolist() == ["inconclusive"]
    assert "a d1 − d2 +12 [+12, +12] (inconclusive: pi-star-offline of d1 reaches 70.0" in board.loc[0, "reason"]


def test_a_failing_comparison_outweighs_an_inconclusive_one():
    data = curves(reach={**REACH, "few": [4, 4, 4, 4, 4, 4]})
    data = data[(data["strategy"] != "few") | (data["seed"] < 3)]  # few: 3 seeds, −8, −12, −8 against slow
    claims = {"claims": [claim(pairs=[["good", "slow"], ["few", "slow"]]),
                         claim(pairs=[["slow", "good"], ["few", "slow"]]),
                         claim(pairs=[["good", "slow"], ["slow", "good"], ["few", "slow"]])]}
    board = scoreboard(data, claims)
    assert board["verdict"].tolist() == ["inconclusive", "not", "partly"]
    assert board.loc[2, "reason"].startswith("1/3 hold, 1 inconclusive: good − slow -8")
    assert "few − slow -9 [-12, -8] (inconclusive: 3 seeds, fewer than 5)" in board.loc[2, "reason"]


def test_auc_is_the_mean_of_the_step_wise_curve():
    tiny = pd.DataFrame({"n_prefs": [8, 0, 4], "score": [100.0, 0.0, 50.0]})
    assert score_auc(tiny) == 25.0  # (0·4 + 50·4) / 8; the score at the budget spans no width
    assert score_auc(pd.DataFrame({"n_prefs": [0], "score": [42.0]})) == 42.0
    # good jumps to 100 at N_p 4 or 8 of 20: auc 80 or 60; slow at 12 or 16: 40 or 20
    board = scoreboard(curves(), {"claims": [claim(pairs=[["good", "slow"]], measure=["auc", "final_score"])]})
    assert board["verdict"].tolist() == ["reproduced", "not"]  # both end at 100
    assert board.loc[0, "ours"] == "good: 70.0 ± 8.8; slow: 30.0 ± 8.8"
    assert "1/1 hold: good − slow +40.0 [+40.0, +40.0]" == board.loc[0, "reason"]


def test_no_worse_claims_allow_the_tolerance():
    claims = {"claims": [claim(kind="no_worse", tolerance=10, pairs=[["slow", "good"]]),  # slow − good = +8
                         claim(kind="no_worse", tolerance=4, pairs=[["slow", "good"]]),
                         claim(kind="no_worse", tolerance=0, pairs=[["good", "slow"]]),
                         claim(kind="no_worse", tolerance=90, pairs=[["slow", "good"]], measure="score@4"),
                         claim(kind="no_worse", tolerance=10, pairs=[["slow", "good"]], measure="score@4")]}
    board = scoreboard(curves(), claims)
    assert board["verdict"].tolist() == ["reproduced", "not", "reproduced", "reproduced", "not"]
    assert "slow − good (tolerance 10) +8 [+8, +8]" in board.loc[0, "reason"]
    assert "slow − good (tolerance 90) -50.0 [-83.3, -16.7]" in board.loc[3, "reason"]  # 100 or 0 at N_p = 4


def test_a_score_at_a_budget_and_a_missing_environment():
    claims = {"claims": [claim(pairs=[["good", "slow"]], measure="score@4"),
                         claim(env="elsewhere", pairs=[["a", "b"]])]}
    board = scoreboard(curves(), claims)
    assert board["verdict"].tolist() == ["reproduced", "not run"]
    assert "good − slow +50.0" in board.loc[0, "reason"]  # at N_p = 4 good scores 100 on half the seeds, slow 0


def with_accuracies(frame: pd.DataFrame, per_dataset: dict[str, float]) -> pd.DataFrame:
    """``frame`` with both accuracies ``per_dataset[dataset]`` + the seed on the strategies' rows,
    NaN on the references' (as the loop writes them)."""
    refs = frame["strategy"].isin(["pi-star", "pi-star-offline", "random"])
    value = frame["dataset"].map(per_dataset) + frame["seed"]
    return frame.assign(transition_accuracy=value.where(~refs), preference_accuracy=value.where(~refs))


def test_model_accuracies_at_a_budget_are_judged_as_a_trend_and_as_interior():
    sizes = {"small": 40.0, "mid": 60.0, "large": 90.0}
    frame = with_accuracies(curves(datasets=tuple(sizes), reach={"good": [4] * 6}), sizes)
    at = ["transition_accuracy@8", "preference_accuracy@8"]
    rises = claim(kind="trend", falls=False, strategies=["good"], datasets=list(sizes), measure=at)
    interior = claim(claim="i", kind="interior", strategies=["good"], datasets=list(sizes), measure=at)
    board = scoreboard(frame, {"claims": [rises, interior]})
    assert board["verdict"].tolist() == ["reproduced", "reproduced", "not", "not"]
    assert "good small − large -50.0" in board.loc[0, "reason"]
    assert "good highest at the end large" in board.loc[2, "reason"]
    peaked = with_accuracies(curves(datasets=tuple(sizes), reach={"good": [4] * 6}),
                             {"small": 40.0, "mid": 95.0, "large": 90.0})
    assert scoreboard(peaked, {"claims": [interior]})["verdict"].tolist() == ["reproduced", "reproduced"]


def test_curves_that_record_no_accuracy_leave_an_accuracy_claim_not_run():
    trend = claim(kind="trend", falls=False, strategies=["good"], datasets=["paper", "paper"],
                  measure=["transition_accuracy@8", "preference_accuracy@8"])
    board = scoreboard(curves(), {"claims": [trend]})
    assert board["verdict"].tolist() == ["not run", "not run"]


def test_n_p_to_within_epsilon_of_pi_star_offline():
    frame = curves(reach={"half": [4, 8, 4, 8, 4, 8], "never": [None] * 6}, offline=50.0)  # within 20 of 50
    frame.loc[(frame["strategy"] == "half") & (frame["score"] == 100.0), "score"] = 40.0  # never 80
    claims = {"claims": [claim(pairs=[["half", "never"]], measure=["np_to_offline", "np_to_eps"])]}
    board = scoreboard(frame, claims)
    assert board["verdict"].tolist() == ["reproduced", "inconclusive"]  # 50 < 80: N_p to 80 says nothing
    assert "half: 6 ± 2 (6/6 reached); never: 20 ± 0 (0/6 reached)" == board.loc[0, "ours"]
    assert "half − never -14 [-15, -13]" in board.loc[0, "reason"]
    without = scoreboard(frame[frame["strategy"] != "pi-star-offline"], claims)
    assert without["verdict"].tolist() == ["not run", "not"]  # no reference: N_p to 80 is judged as it is
    assert "half: – (no pi-star-offline)" in without.loc[0, "ours"]


def test_trend_and_interior_claims():
    reach = {"a": {"d1": [16] * 6, "d2": [12, 16, 12, 16, 12, 16], "d3": [4, 8, 4, 8, 4, 8]}}
    data = curves(("d1", "d2", "d3"), reach)
    trend = claim(kind="trend", strategies=["a"], datasets=["d1", "d2", "d3"])
    assert scoreboard(data, {"claims": [trend]})["verdict"].tolist() == ["reproduced"]
    rising = {**trend, "falls": False}
    assert scoreboard(data, {"claims": [rising]})["verdict"].tolist() == ["not"]
    scores = {**trend, "falls": False, "measure": "auc"}  # auc 20 → 30 → 70: rises
    board = scoreboard(data, {"claims": [scores]})
    assert board["verdict"].tolist() == ["reproduced"] and board.loc[0, "ours"] == "a: 20.0 → 30.0 → 70.0"
    interior = claim(kind="interior", strategies=["a"], datasets=["d1", "d3", "d2"])
    board = scoreboard(data, {"claims": [interior]})
    assert board["verdict"].tolist() == ["reproduced"] and "a d1 − d3 +10" in board.loc[0, "reason"]
    at_an_end = claim(kind="interior", strategies=["a"], datasets=["d1", "d2", "d3"])
    board = scoreboard(data, {"claims": [at_an_end]})
    assert board["verdict"].tolist() == ["not"] and "a lowest at the end d3" in board.loc[0, "reason"]
    reach["b"] = {"d1": [16] * 6, "d2": [12, 16, 12, 16, 12, 16], "d3": [8] * 6}  # lowest inside for b only
    two = claim(kind="interior", strategies=["a", "b"], datasets=["d1", "d3", "d2"])
    board = scoreboard(curves(("d1", "d2", "d3"), reach), {"claims": [two]})
    assert board["verdict"].tolist() == ["reproduced"]
    reach["b"]["d2"] = [4] * 6
    board = scoreboard(curves(("d1", "d2", "d3"), reach), {"claims": [two]})
    assert board["verdict"].tolist() == ["partly"] and "b lowest at the end d2" in board.loc[0, "reason"]


def test_claims_of_a_suite_see_only_its_trials_and_their_references():
    data = curves()
    mine = of_trials(data, {"paper_good_0", "paper_good_1"})
    assert set(mine["strategy"]) == {"good", "pi-star", "pi-star-offline", "random"}
    assert set(mine["seed"]) == {0, 1}
    board = scoreboard(data, {"claims": [claim(suite="s", pairs=[["good", "slow"]])]},
                       suite_trials=lambda name: {"paper_good_0", "paper_good_1"})
    assert board["verdict"].tolist() == ["not run"]  # slow's trials are not the suite's


def test_another_learners_references_of_the_same_seed_are_not_a_trials():
    """A folder of an older run beside (another learner's references of the same env, dataset and
    seed, as ``results/paper``'s ``sb3-sac`` HalfCheetah trials beside ``results/paper-halfcheetah``)
    changes neither the trials' ``pi-star-offline`` nor the reach of ``N_p`` to 100 − ε."""
    frame = curves(reach={"half": [4, 8, 4, 8, 4, 8], "never": [None] * 6}, offline=90.0)
    old = frame[frame["strategy"].isin(["pi-star", "pi-star-offline", "random"])].assign(
        learner="other", trial_id=lambda f: "old_" + f["trial_id"])
    old.loc[old["strategy"] == "pi-star-offline", "score"] = 0.0  # the old learner could not learn
    both = pd.concat([frame, old], ignore_index=True)
    claims = {"claims": [claim(suite="s", pairs=[["half", "never"]], measure=["np_to_eps", "np_to_offline"])]}
    ids = {f"paper_{name}_{seed}" for name in ("half", "never") for seed in range(6)}
    alone = scoreboard(frame, claims, suite_trials=lambda name: ids)
    beside = scoreboard(both, claims, suite_trials=lambda name: ids)
    assert alone["verdict"].tolist() == beside["verdict"].tolist() == ["reproduced", "reproduced"]
    assert alone["reason"].tolist() == beside["reason"].tolist()
    assert set(of_trials(both, ids)["learner"]) == {"dp"}


FINE = "{kind: ahead, claim: first, section: Table 2, env: e, paper: p, page: x, pairs: [[a, b]]}"


@pytest.mark.parametrize("second, message", [
    ("{kind: ahead, claim: c, env: e, paper: p, page: x, pairs: [[a, b]]}", "claims[1] ('c'): field 'section' is "
                                                                           "missing"),
    ("{kind: ahead, claim: c, section: S, env: e, paper: p, page: x}", "claims[1] ('c'): field 'pairs' must be"),
    ("{kind: sideways, claim: c, section: S, env: e, paper: p, page: x}", "claims[1] ('c'): field 'kind' must be "
                                                                         "one of"),
    ("{kind: trend, claim: c, section: S, env: e, paper: p, page: x, strategies: [a], datasets: [d]}",
     "claims[1] ('c'): field 'datasets' must list two or more"),
    ("{kind: ahead, claim: c, section: S, env: e, paper: p, page: x, pairs: [[a, b]], measure: [auc, best]}",
     "claims[1] ('c'): field 'measure' must be"),
    ("{kind: ahead, claim: c, section: S, env: e, paper: p, page: x, pairs: [[a, b]], "
     "measure: transition_accuracy}",
     "claims[1] ('c'): field 'measure' must be one of np_to_eps, np_to_offline, final_score, auc or COLUMN@N"),
    ("{kind: no_worse, claim: c, section: S, env: e, paper: p, page: x, pairs: [[a, b]]}",
     "claims[1] ('c'): field 'tolerance' must be a number"),
    ("{kind: no_worse, claim: c, section: S, env: e, paper: p, page: x, pairs: [[a, b]], tolerance: .nan}",
     "claims[1] ('c'): field 'tolerance' must be a number"),
    ("{kind: ahead, claim: c, section: S, env: e, paper: p, page: x, pairs: [[a, b]], tolerance: 2}",
     "claims[1] ('c'): field 'tolerance' is for no_worse claims only"),
    ("{kind: ahead, claim: c, section: S, env: e, paper: p, page: x, pairs: [[a, b]], falls: true}",
     "claims[1] ('c'): field 'falls' must be true or false, on a trend claim only"),
    ("{kind: ahead, claim: c, section: S, env: e, paper: p, page: x, pair: [[a, b]]}",
     "claims[1] ('c'): field 'pair' is not a claim field"),
    ("{kind: ahead, section: S, env: e, paper: p, page: x, pairs: [[a, b]]}", "claims[1]: field 'claim'"),
    ("{kind: ahead, claim: first, section: S, env: e, paper: p, page: x, pairs: [[a, b]]}",
     "claims[1] ('first'): field 'claim' repeats claims[0]"),
])
def test_a_bad_claim_is_one_line_naming_it_and_its_field(tmp_path: Path, capsys, second, message):
    path = tmp_path / "claims.yaml"
    path.write_text(f"claims: [{FINE}, {second}]")
    with pytest.raises(PbrlBenchError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        load_claims(path)
    run = tmp_path / "run"
    run.mkdir()
    curves().to_csv(run / "curves.csv", index=False)
    assert cli.main(["leaderboard", str(run), "--claims", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("pbrl-bench: error: ") and message in lines[0]


def test_a_file_that_is_not_claims_is_one_line(tmp_path: Path):
    path = tmp_path / "claims.yaml"
    path.write_text("claims: []")
    with pytest.raises(PbrlBenchError, match="non-empty list 'claims'"):
        load_claims(path)


def test_the_readme_block_is_rewritten_between_its_markers():
    board = scoreboard(curves(), {"claims": [claim(pairs=[["good", "slow"]], measure=["np_to_eps", "auc"])]})
    begin, end = markers("paper")
    readme = f"# boards\n\n{begin}\nstale\n{end}\n\nafter\n"
    written = with_block(readme, "paper", verdict_table(board))
    assert written == (f"# boards\n\n{begin}\n| section | claim | measure | det |\n|---|---|---|---|\n"
                       "| Table 2 | c | `np_to_eps` | **reproduced** |\n"
                       "| Table 2 | c | `auc` | **reproduced** |\n\n"
                       f"2 verdicts: 2 reproduced.\n{end}\n\nafter\n")
    assert with_block(written, "paper", verdict_table(board)) == written
    assert with_block("no markers", "paper", "x") == "no markers"
    with pytest.raises(PbrlBenchError, match="never closes them"):
        with_block(f"{begin}\nopen", "paper", "x")


def test_the_cli_judges_a_claims_file_from_anywhere_and_rewrites_the_readme(tmp_path: Path):
    run = tmp_path / "run"
    run.mkdir()
    curves().to_csv(run / "curves.csv", index=False)
    claims = tmp_path / "elsewhere" / "claims.yaml"
    claims.parent.mkdir()
    claims.write_text("claims: [{kind: ahead, claim: c, section: Fig. 1, env: toy, paper: p, page: x.md,\n"
                      "           pairs: [[good, slow]], measure: [np_to_eps, auc]}]\n")
    out = tmp_path / "board" / "paper"
    out.parent.mkdir()
    begin, end = markers("paper")
    (out.parent / "README.md").write_text(f"intro\n{begin}\n{end}\n")
    assert cli.main(["leaderboard", str(run), "--claims", str(claims), "--out", str(out)]) == 0
    page = (out.parent / "paper.md").read_text()
    assert f"--claims {claims} --out {out}" in page and "| **reproduced** |" in page
    written = pd.read_csv(out.parent / "paper.csv")
    assert written["verdict"].tolist() == ["reproduced", "reproduced"]
    direct = scoreboard(curves(), load_claims(claims))
    assert written[["measure", "verdict", "reason"]].equals(direct[["measure", "verdict", "reason"]])
    assert (out.parent / "README.md").read_text() == f"intro\n{begin}\n{verdict_table(written)}\n{end}\n"


def test_the_committed_readme_and_scoreboard_agree():
    board = pd.read_csv(BOARDS / "paper.csv", keep_default_na=False)
    readme = (BOARDS / "README.md").read_text(encoding="utf-8")
    assert markers("paper")[0] in readme
    assert with_block(readme, "paper", verdict_table(board)) == readme  # rewritten from paper.csv: no change
    assert tally(board) in (BOARDS / "paper.md").read_text(encoding="utf-8")


def test_the_committed_claims_file_loads_and_names_installed_suites():
    from pbrl_bench.api import registry

    claims = load_claims(BOARDS / "paper-claims.yaml")["claims"]
    sections = {c["section"] for c in claims}
    assert {"Table 2", "Table 3", "Table 4", "Fig. 1", "Fig. 2", "Fig. 3a", "Fig. 3b", "Fig. 6a",
            "Fig. 6b"} == sections
    installed = set(registry.registry()["suite"])
    assert {c["suite"] for c in claims} - installed <= {"paper-halfcheetah"}
    counted = [c for c in claims if set(COUNTS) & set(c.get("measure", []))]
    assert counted and all(c["measure"] == list(COUNTS) for c in counted)  # every N_p claim on both scales
    curves_read = [c for c in claims if c["section"] in ("Fig. 1", "Fig. 2")]
    assert curves_read and all(c["measure"] == ["auc", "final_score"] for c in curves_read)
