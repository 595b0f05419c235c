"""Wall time of the same trials sealed and unsealed, in one process, alternating.

    python benchmarks/sealed_overhead.py [--repeats 1] [--paper] [--sandbox N]

Runs each trial of a small ``smoke``-like set (``--paper``: a ``paper-tabular``-like one,
budgets 60 and 160) once unsealed and once sealed, alternating so both see the same machine
load, after one warm-up trial of each (torch's first use, the fork server's start). Prints a
markdown table of the summed wall times and checks the curves are identical. ``--sandbox N``
also times ``N`` sandboxed forks alone (``sandbox.probe``: namespaces, mounts, Landlock, seccomp
and limits, what each sealed worker pays on top of its fork).
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from pbrl_bench.trial.loop import run_trial

STRATEGIES = ("oprl-uniform", "oprl-uncertainty", "sim-oprl", "pbop")
SMOKE = (("star-mdp", 12), ("gridworld", 16))
PAPER = (("star-mdp", 60), ("gridworld", 160))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=1, help="seeds per (env, strategy)")
    parser.add_argument("--paper", action="store_true", help="paper-tabular budgets instead of smoke's")
    parser.add_argument("--sandbox", type=int, default=0, help="also time this many sandboxed forks")
    args = parser.parse_args()
    if args.sandbox:
        from pbrl_bench.sealed import sandbox

        start = time.perf_counter()
        for _ in range(args.sandbox):
            assert sandbox.probe() is None
        print(f"sandboxed fork: {1000 * (time.perf_counter() - start) / args.sandbox:.1f} ms each "
              f"({args.sandbox} forks)")
    for sealed in (False, True):
        run_trial(dict(env="star-mdp", strategy="sim-oprl", budget=4, seed=99), sealed=sealed)
    rows = []
    for env, budget in PAPER if args.paper else SMOKE:
        for strategy in STRATEGIES:
            for seed in range(args.repeats):
                config = dict(env=env, strategy=strategy, budget=budget, seed=seed)
                times, curves = {}, {}
                for sealed in (False, True):
                    start = time.perf_counter()
                    curves[sealed] = run_trial(config, sealed=sealed).drop(columns="sealed")
                    times[sealed] = time.perf_counter() - start
                pd.testing.assert_frame_equal(curves[False], curves[True], check_exact=True)
                rows.append(dict(env=env, budget=budget, strategy=strategy, seed=seed,
                                 unsealed_s=times[False], sealed_s=times[True]))
    table = pd.DataFrame(rows)
    total = table[["unsealed_s", "sealed_s"]].sum()
    print("| " + " | ".join(table.columns) + " |\n|" + "---|" * len(table.columns))
    for row in table.round(2).itertuples(index=False):
        print("| " + " | ".join(map(str, row)) + " |")
    print(f"\ntotal: unsealed {total.unsealed_s:.1f} s, sealed {total.sealed_s:.1f} s, "
          f"overhead {100 * (total.sealed_s / total.unsealed_s - 1):+.1f}%; curves identical")


if __name__ == "__main__":
    main()
