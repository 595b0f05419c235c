"""How informative a run's queries were: the share of pairs whose true returns tie.

Usage: ``python benchmarks/query_ties.py RUN_DIR`` (a ``pbrl-bench run`` output folder).

Reads every finished trial's ``queries.jsonl`` and prints per (env, strategy, labeller) the
queries, the share whose two true returns are equal (the label then carries no information
about which is better), the share where both are exactly 0, and the shares the labeller
answered ``equal`` or ``skip``.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import yaml


def tally(run: Path) -> dict[tuple[str, str, str], list[int]]:
    counts: dict[tuple[str, str, str], list[int]] = defaultdict(lambda: [0, 0, 0, 0, 0])
    for log in sorted((run / "finished").glob("*/queries.jsonl")):
        config = yaml.safe_load((log.parent / "config.yaml").read_text())
        key = (config["env"], config["strategy"], str(config.get("labeller")))
        for line in log.read_text().splitlines():
            query = json.loads(line)
            first, second = query["first_return"], query["second_return"]
            counts[key][0] += 1
            counts[key][1] += first == second
            counts[key][2] += first == second == 0
            counts[key][3] += query.get("answer") == "equal"
            counts[key][4] += query.get("answer") == "skip"
    return counts


if __name__ == "__main__":
    print("| env | strategy | labeller | queries | tied returns | both 0 | answered equal | skipped |\n"
          "|---|---|---|---|---|---|---|---|")
    for (env, strategy, labeller), (n, ties, zeros, equal, skips) in sorted(tally(Path(sys.argv[1])).items()):
        print(f"| {env} | {strategy} | {labeller} | {n} | {ties / n:.0%} | {zeros / n:.0%} | {equal / n:.0%} "
              f"| {skips / n:.0%} |")
