"""How often a run's queried trajectories take actions the offline data never took.

Usage: ``python benchmarks/unseen_queries.py RUN_DIR [RUN_DIR ...]`` (``pbrl-bench run`` output
folders whose trials kept ``queries.jsonl``; tabular environments).

For every finished trial, each queried trajectory's decisions ``(s, a)`` are looked up in the
visit counts of its seed's offline data. Prints per (folder, env, strategy, labeller) the trials,
the decisions queried, the share of them at an ``(s, a)`` the data never took, and the share of
queried trajectories with at least one such decision. Under ``u_T_unseen: max`` such a decision
costs ``2·r_max`` of ``u_T``; under ``disagreement`` only what the members disagree there.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from pbrl_bench.api import registry
from pbrl_bench.experiment.datasets import load_offline


def visits(env_name: str, dataset: str, seed: int) -> np.ndarray:
    """(S, A) how often seed ``seed``'s offline data took each (s, a)."""
    env = registry.environment(env_name)
    data = load_offline(env, dataset, seed)
    counts = np.zeros((env.observation_space.n, env.action_space.n), np.int64)  # type: ignore[attr-defined]
    mask = data.mask
    np.add.at(counts, (data.observations[:, :-1][mask].astype(int), data.actions[mask].astype(int)), 1)
    return counts


def tally(run: Path) -> dict[tuple[str, str, str], list[int]]:
    """(env, strategy, labeller) -> [trials, decisions, unseen decisions, trajectories, with one]."""
    counts: dict[tuple[str, str, str], list[int]] = defaultdict(lambda: [0, 0, 0, 0, 0])
    tables: dict[tuple[str, str, int], np.ndarray] = {}
    for log in sorted((run / "finished").glob("*/queries.jsonl")):
        config = yaml.safe_load((log.parent / "config.yaml").read_text())
        key = (config["env"], config["strategy"], str(config.get("labeller")))
        where = (config["env"], config.get("dataset", "paper"), int(config["seed"]))
        if where not in tables:
            tables[where] = visits(*where)
        seen = tables[where]
        counts[key][0] += 1
        for line in log.read_text().splitlines():
            query = json.loads(line)
            for side in ("first", "second"):
                obs, actions = query[side]["observations"], query[side]["actions"]
                unseen = sum(seen[s, a] == 0 for s, a in zip(obs, actions))
                counts[key][1] += len(actions)
                counts[key][2] += unseen
                counts[key][3] += 1
                counts[key][4] += unseen > 0
    return counts


if __name__ == "__main__":
    print("| run | env | strategy | labeller | trials | decisions queried | at unseen (s, a) "
          "| trajectories with one |\n|---|---|---|---|---|---|---|---|")
    for folder in sys.argv[1:]:
        for (env, strategy, labeller), (n, steps, unseen, trajs, with_one) in sorted(tally(Path(folder)).items()):
            print(f"| {Path(folder).name} | {env} | {strategy} | {labeller} | {n} | {steps} | "
                  f"{unseen / max(steps, 1):.1%} | {with_one / max(trajs, 1):.1%} |")
