"""The scoreboard of the paper's claims (``leaderboard --claims``) on hand-made curves."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench import PbrlBenchError
from pbrl_bench.report.scoreboard import load_claims, of_trials, scoreboard, to_markdown
from pbrl_bench.run import cli

REACH = {"good": [4, 8, 4, 8, 4, 8], "slow": [12, 16, 12, 16, 12, 16], "never": [None] * 6}
"""N_p at which each hand-made strategy's score jumps to 100 per seed (None: it stays at 0)."""


def curves(datasets=("paper",), reach=REACH, budget=20) -> pd.DataFrame:
    rows = []
    for dataset in datasets:
        for seed in range(6):
            for name in ("pi-star", "pi-star-offline", "random"):
                rows.append(dict(env="toy", dataset=dataset, strategy=name, labeller="det", learner="dp",
                                 seed=seed, online=False, n_prefs=0, score={"random": 0}.get(name, 100.0),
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
    return {"claim": "c", "env": "toy", "paper": "p", "page": "x.md", "kind": "ahead", **fields}


def test_ahead_claims_are_judged_by_paired_differences():
    claims = {"claims": [claim(pairs=[["good", "slow"], ["good", "never"]]),
                         claim(pairs=[["good", "slow"], ["slow", "good"]]),
                         claim(pairs=[["never", "good"]]),
                         claim(pairs=[["good", "missing"]]),
                         claim(pairs=[["good", "never"]], measure="final_score")]}
    board = scoreboard(curves(), claims)
    assert board["verdict"].tolist() == ["reproduced", "partly", "not", "not run", "reproduced"]
    assert "good − slow -8 [-8, -8]" in board.loc[0, "reason"] and "2/2 hold" in board.loc[0, "reason"]
    assert "good: 6 ± 2 (6/6 reached)" in board.loc[0, "ours"]
    assert "never: 20 ± 0 (0/6 reached)" in board.loc[0, "ours"]
    assert "good − never +100.0 [+100.0, +100.0]" in board.loc[4, "reason"]
    text = to_markdown(board)
    assert "| **reproduced** |" in text and "5 verdicts: 2 reproduced, 1 partly, 1 not, 1 not run." in text


def test_a_comparison_of_fewer_than_five_seeds_never_holds():
    few = curves()
    few = few[few["seed"] < 4]  # four seeds, every one of them with good ahead of slow
    board = scoreboard(few, {"claims": [claim(pairs=[["good", "slow"]])]})
    assert board.loc[0, "verdict"] == "not"
    assert "0/1 hold: good − slow (4 seeds, fewer than 5) -8 [-8, -8]" in board.loc[0, "reason"]
    assert scoreboard(curves()[lambda c: c["seed"] < 5],
                      {"claims": [claim(pairs=[["good", "slow"]])]}).loc[0, "verdict"] == "reproduced"


def test_a_score_at_a_budget_and_a_missing_environment():
    claims = {"claims": [claim(pairs=[["good", "slow"]], measure="score@4"),
                         claim(env="elsewhere", pairs=[["a", "b"]])]}
    board = scoreboard(curves(), claims)
    assert board["verdict"].tolist() == ["reproduced", "not run"]
    assert "good − slow +50.0" in board.loc[0, "reason"]  # at N_p = 4 good scores 100 on half the seeds, slow 0


def test_n_p_to_within_epsilon_of_pi_star_offline():
    frame = curves(reach={"half": [4, 8, 4, 8, 4, 8], "never": [None] * 6})
    frame.loc[frame["strategy"] == "pi-star-offline", "score"] = 50.0  # target: within 20 of 50
    frame.loc[(frame["strategy"] == "half") & (frame["score"] == 100.0), "score"] = 40.0  # never 80
    claims = {"claims": [claim(pairs=[["half", "never"]], measure="np_to_offline"),
                         claim(pairs=[["half", "never"]])]}
    board = scoreboard(frame, claims)
    assert board["verdict"].tolist() == ["reproduced", "not"]
    assert "half: 6 ± 2 (6/6 reached); never: 20 ± 0 (0/6 reached)" == board.loc[0, "ours"]
    assert "half − never -14 [-15, -13]" in board.loc[0, "reason"]
    without = scoreboard(frame[frame["strategy"] != "pi-star-offline"], claims)
    assert without["verdict"].tolist() == ["not run", "not"]
    assert "half: – (no pi-star-offline)" in without.loc[0, "ours"]


def test_trend_and_interior_claims():
    reach = {"a": {"d1": [16] * 6, "d2": [12, 16, 12, 16, 12, 16], "d3": [4, 8, 4, 8, 4, 8]}}
    data = curves(("d1", "d2", "d3"), reach)
    trend = claim(kind="trend", strategies=["a"], datasets=["d1", "d2", "d3"])
    assert scoreboard(data, {"claims": [trend]})["verdict"].tolist() == ["reproduced"]
    rising = {**trend, "falls": False}
    assert scoreboard(data, {"claims": [rising]})["verdict"].tolist() == ["not"]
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


@pytest.mark.parametrize("text, message", [
    ("claims: []", "non-empty list 'claims'"),
    ("claims: [{kind: ahead, claim: c, env: e, paper: p, page: x}]", "'pairs' must be a list"),
    ("claims: [{kind: sideways, claim: c, env: e, paper: p, page: x}]", "kind must be one of"),
    ("claims: [{kind: trend, claim: c, env: e, paper: p, page: x, strategies: [a], datasets: [d]}]",
     "two or more"),
    ("claims: [{kind: ahead, claim: c, env: e, paper: p, page: x, pairs: [[a, b]], measure: best}]",
     "measure must"),
    ("claims: [{kind: ahead, claim: c, paper: p, page: x, pairs: [[a, b]]}]", "missing 'env'"),
])
def test_a_bad_claims_file_is_one_line(tmp_path: Path, text, message):
    path = tmp_path / "claims.yaml"
    path.write_text(text)
    with pytest.raises(PbrlBenchError, match=message):
        load_claims(path)


def test_the_committed_claims_file_loads_and_names_installed_suites():
    from pbrl_bench.run import registry

    claims = load_claims(Path(__file__).parents[1] / "leaderboards" / "paper-claims.yaml")["claims"]
    sections = {c["section"] for c in claims}
    assert {"Table 2", "Table 3", "Table 4", "Fig. 1", "Fig. 2", "Fig. 3a", "Fig. 3b"} == sections
    installed = set(registry.registry()["suite"])
    assert {c["suite"] for c in claims} - installed <= {"paper-halfcheetah"}


def test_the_cli_writes_the_scoreboard(tmp_path: Path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    curves().to_csv(run / "curves.csv", index=False)
    claims = tmp_path / "claims.yaml"
    claims.write_text("claims: [{kind: ahead, claim: c, env: toy, paper: p, page: x.md, pairs: [[good, slow]]}]\n")
    out = tmp_path / "board" / "paper"
    assert cli.main(["leaderboard", str(run), "--claims", str(claims), "--out", str(out)]) == 0
    page = (out.parent / "paper.md").read_text()
    assert f"--claims {claims} --out {out}" in page and "| **reproduced** |" in page
    assert pd.read_csv(out.parent / "paper.csv")["verdict"].tolist() == ["reproduced"]
