"""Sim-OPRL's and PbOP's selection within a batch: per query (fresh rollouts, the models fixed
within the batch) or per batch (one simulation serves the whole batch)."""

from __future__ import annotations

import json

import pytest

import pbrl_bench
from pbrl_bench import PbrlBenchError


def batches(folder) -> list[list[frozenset[str]]]:
    """Per round of the trial in ``folder``, the queried pairs as sets of their two contents."""
    rounds: dict[int, list[frozenset[str]]] = {}
    for line in (folder / "queries.jsonl").read_text().splitlines():
        q = json.loads(line)
        sides = [json.dumps([q[s]["observations"], q[s]["actions"]]) for s in ("first", "second")]
        rounds.setdefault(q["round"], []).append(frozenset(sides))
    return [rounds[k] for k in sorted(rounds)]


def test_per_query_selection_asks_no_pair_twice_in_a_batch(tmp_path):
    base = dict(env="gridworld", strategy="sim-oprl", budget=8, batch_size=8, seed=3)
    pbrl_bench.run_trial(base, trial_dir=tmp_path / "query")
    pbrl_bench.run_trial({**base, "readings": {"selection": "per-batch"}}, trial_dir=tmp_path / "batch")
    [per_query] = batches(tmp_path / "query")
    [per_batch] = batches(tmp_path / "batch")
    assert len(per_query) == len(per_batch) == 8
    assert len(set(per_query)) == 8  # fresh rollouts per query, an asked pair left out
    assert per_query != per_batch


def test_an_unknown_selection_is_refused_in_one_line():
    with pytest.raises(PbrlBenchError, match="reading 'selection' must be one of per-query, per-batch, "
                                             "got 'each'"):
        pbrl_bench.run_trial(dict(env="gridworld", strategy="sim-oprl", budget=4, readings={"selection": "each"}))


NEITHER = {"oracle_cut": "feasible", "selection": "per-batch"}


@pytest.mark.parametrize("strategy, unused", [("oprl-uniform", NEITHER), ("oprl-uncertainty", NEITHER),
                                              ("pbop", {"oracle_cut": "feasible"})])
def test_a_strategy_s_curve_does_not_depend_on_the_readings_it_declares_unused(strategy, unused):
    """``readings_used`` decides how a trial archived before a reading was named is read: the
    readings a strategy leaves out must leave its curve unchanged, to the bit."""
    from pbrl_bench.api import registry

    assert not set(unused) & set(registry.get("strategy", strategy).factory.readings_used)
    base = dict(env="star-mdp", strategy=strategy, budget=6, batch_size=3, seed=1)
    default = pbrl_bench.run_trial(base)
    other = pbrl_bench.run_trial({**base, "readings": unused})
    assert (default["readings"] != other["readings"]).all()
    columns = [c for c in default.columns if c != "readings"]
    assert default[columns].equals(other[columns])
