"""One strategy against baselines, paired by seed, on hand-made curves: ahead, behind, no
difference and the scoreboard's inconclusive rules."""

from __future__ import annotations

import pandas as pd

from pbrl_bench.report import versus


def _curve(strategy: str, seed: int, scores: list[float], env: str = "star-mdp") -> pd.DataFrame:
    return pd.DataFrame({
        "env": env, "dataset": "paper", "strategy": strategy, "labeller": "bradley-terry", "learner": "tabular-dp",
        "seed": seed, "online": False, "n_prefs": [4 * i for i in range(len(scores))], "score": scores,
        "value": scores, "stderr": 0.0})


def _refs(seed: int, offline: float, env: str = "star-mdp") -> pd.DataFrame:
    return pd.concat([_curve(name, seed, [score], env) for name, score in
                      (("pi-star", 100.0), ("pi-star-offline", offline), ("random", 0.0))])


def _board(seeds: int, mine: list[float], base: dict[str, list[float]], offline: float = 100.0) -> pd.DataFrame:
    """MINE reaches its scores after 4 preferences; each baseline after 8."""
    frames = [_refs(s, offline) for s in range(seeds)]
    frames += [_curve("mine", s, [0, mine[s], mine[s]]) for s in range(seeds)]
    frames += [_curve(name, s, [0, 0, scores[s]]) for name, scores in base.items() for s in range(seeds)]
    return versus.versus(pd.concat(frames, ignore_index=True), "mine").set_index(["baseline", "measure"])


def test_a_strategy_ahead_behind_and_level_with_its_baselines():
    table = _board(6, [90, 91, 92, 93, 94, 95], {"weak": [50, 51, 52, 53, 54, 55], "strong": [99] * 6,
                                                 "level": [95, 90, 93, 92, 91, 94]})
    assert table.loc[("weak", "final_score"), "verdict"] == "ahead"
    assert table.loc[("strong", "final_score"), "verdict"] == "behind"
    assert table.loc[("level", "final_score"), "verdict"] == "no difference"  # differences ±5 around 0
    # mine reaches 80 at N_p = 4 on every seed, every baseline at 8: ahead of all on the count
    assert (table.xs("np_to_eps", level="measure")["verdict"] == "ahead").all()
    assert "mine − weak +40.0 [" in table.loc[("weak", "final_score"), "detail"]
    assert "mine: 92.5 ±" in table.loc[("weak", "final_score"), "ours"]


def test_fewer_than_five_seeds_or_an_unreachable_target_is_inconclusive():
    few = _board(4, [90] * 4, {"weak": [10] * 4})
    assert (few["verdict"] == "inconclusive").all()
    assert "4 seeds, fewer than 5" in few.loc[("weak", "final_score"), "detail"]
    low = _board(6, [90] * 6, {"weak": [10] * 6}, offline=60.0)  # pi-star-offline below 100 − ε = 80
    assert low.loc[("weak", "np_to_eps"), "verdict"] == "inconclusive"
    assert low.loc[("weak", "final_score"), "verdict"] == "ahead"


def test_the_markdown_names_the_rules_and_tallies_the_verdicts():
    curves = pd.concat([_refs(s, 100.0) for s in range(5)] + [_curve("mine", s, [0, 90]) for s in range(5)]
                       + [_curve("base", s, [0, 10]) for s in range(5)], ignore_index=True)
    text = versus.to_markdown(versus.versus(curves, "mine"), "mine")
    assert text.startswith("## mine against the baselines")
    assert "| star-mdp | paper | bradley-terry | base | `final_score` |" in text and "**ahead**" in text
    # N_p: base never reaches 80 and counts as its budget, 4, as mine does; auc: both hold 0 over [0, 4]
    assert text.rstrip().endswith("4 comparisons: 1 ahead, 3 no difference.")
    assert versus.versus(curves[curves["strategy"] != "base"], "mine").empty
