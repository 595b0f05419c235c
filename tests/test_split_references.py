"""``references: split``: a seed's references as three trials, one per policy they train, whose rows
together are the whole trial's; a bad layout or part is one line."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.api.references import REFERENCE_PARTS, REFERENCE_ROWS
from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.suite import expand, load_suite

SUITE = {"name": "parts", "seeds": 2, "labeller": "bradley-terry", "learner": "tabular-dp",
         "strategies": ["oprl-uniform"], "experiments": [{"env": "star-mdp", "budget": 4}]}


def _suite(tmp_path: Path, **fields) -> Path:
    path = tmp_path / "parts.yaml"
    path.write_text(yaml.safe_dump({**SUITE, **fields}))
    return path


def test_a_split_experiment_gives_one_references_trial_per_part_and_seed(tmp_path):
    whole = [t for t in expand(load_suite(_suite(tmp_path))) if t.kind == "references"]
    assert [(t.strategy, t.seed) for t in whole] == [("references", 0), ("references", 1)]
    split = [t for t in expand(load_suite(_suite(tmp_path, references="split"))) if t.kind == "references"]
    assert [(t.strategy, t.seed) for t in split] == [(p, s) for s in (0, 1) for p in REFERENCE_PARTS]
    assert len({t.trial_id for t in split}) == 6 and not {t.trial_id for t in split} & {t.trial_id for t in whole}
    per_experiment = {**SUITE, "experiments": [{"env": "star-mdp", "budget": 4, "references": "split"},
                                               {"env": "gridworld", "budget": 4}]}
    path = tmp_path / "mixed.yaml"
    path.write_text(yaml.safe_dump(per_experiment))
    refs = [(t.env, t.strategy) for t in expand(load_suite(path), seeds=1) if t.kind == "references"]
    assert refs == [("star-mdp", p) for p in REFERENCE_PARTS] + [("gridworld", "references")]


def test_a_bad_layout_or_part_is_one_line(tmp_path):
    with pytest.raises(PbrlBenchError) as info:
        load_suite(_suite(tmp_path, references="halves"))
    assert str(info.value).endswith("experiments[0].references: expected one of whole, split, got 'halves'")
    with pytest.raises(PbrlBenchError) as info:
        TrialConfig(env="star-mdp", strategy="oprl-uniform", kind="references", budget=1)
    assert str(info.value) == ("a references trial's strategy must be one of references, pi-star-offline, "
                               "pessimism-only, zero-reward, got 'oprl-uniform'")


def test_the_parts_rows_together_are_the_whole_trials():
    """On Star MDP, whose policies are evaluated exactly, every row of the parts equals the whole's."""
    base = {"env": "star-mdp", "seed": 1, "kind": "references", "budget": 1, "learner": "tabular-dp"}
    whole = pbrl_bench.run_trial({**base, "strategy": "references"}).set_index("strategy")
    assert list(whole.index) == list(REFERENCE_ROWS)
    rows = {}
    for part, names in REFERENCE_PARTS.items():
        curve = pbrl_bench.run_trial({**base, "strategy": part}).set_index("strategy")
        assert list(curve.index) == list(names)
        rows.update(curve[["value", "score", "stderr"]].to_dict("index"))
    assert set(rows) == set(REFERENCE_ROWS)
    for name in REFERENCE_ROWS:
        assert rows[name] == whole.loc[name, ["value", "score", "stderr"]].to_dict(), name
