"""The board of readings: which verdicts of the claims a reading other than the default flips.

Each variant is a run folder of the same suites run under other readings (``run --reading
NAME=VALUE``), or other settings (``run --termination``, ``--learner``:
:data:`pbrl_bench.experiment.suite.OVERRIDDEN`). Its readings are read off its curves (column
``readings``, and each setting's own column); its trials are sorted into suites by the ids
those suites give under those readings, and its scoreboard is set beside the default one, claim
by claim (:func:`flips`). :func:`dependence` says, per row of the default scoreboard, whether its
verdict holds under every reading tried or which readings it depends on.
"""

from __future__ import annotations

import pandas as pd

from pbrl_bench.api import registry
from pbrl_bench.experiment.defaults import setting
from pbrl_bench.experiment.readings import offered, parse
from pbrl_bench.experiment.suite import OVERRIDDEN

ROW_KEY = ["claim", "measure", "labeller"]
"""A verdict of a scoreboard: one claim, on one measure, under one labeller."""


def overrides(curves: pd.DataFrame) -> dict[str, str]:
    """The readings of a variant's curves (as :func:`pbrl_bench.run.cli` reads them, every reading
    named) that are not their environment's default: what it was run with (``--reading``, and a
    setting ``--termination`` or ``--learner`` gave a value other than the environment's default),
    or what the harness did before the reading was named; ``{}`` for curves of the defaults."""
    chosen: dict[str, str] = {}
    for env, described in curves[["env", "readings"]].dropna().drop_duplicates().itertuples(index=False):
        defaults = {name: values[0] for name, values in offered(registry.environment(env)).items()}
        chosen.update({k: v for k, v in parse(described).items() if defaults.get(k) != v})
    for name in (n for n in OVERRIDDEN if n in curves.columns):
        for env, value in curves[["env", name]].dropna().drop_duplicates().itertuples(index=False):
            if value != setting(name, None, registry.environment(env)):
                chosen[name] = str(value)
    return dict(sorted(chosen.items()))


def flips(default: pd.DataFrame, variants: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per verdict a variant changes: reading (the variant's label), section, claim,
    measure, labeller, the default verdict, the variant's and the variant's measured reason.
    Verdicts a variant did not run (no curves of its claim) are left out."""
    rows = []
    base = default.set_index(ROW_KEY)
    for label, board in variants.items():
        for row in board.itertuples(index=False):
            key = (row.claim, row.measure, row.labeller)
            if row.verdict == "not run" or key not in base.index:
                continue
            before = base.loc[key]
            if before["verdict"] != row.verdict:
                rows.append({"reading": label, "section": row.section, "claim": row.claim,
                             "measure": row.measure, "labeller": row.labeller, "default": before["verdict"],
                             "under the reading": row.verdict, "reason under the reading": row.reason})
    return pd.DataFrame(rows, columns=["reading", "section", "claim", "measure", "labeller", "default",
                                       "under the reading", "reason under the reading"])


def dependence(default: pd.DataFrame, variants: dict[str, pd.DataFrame]) -> pd.Series:
    """Per row of ``default``: ``"every reading tried"`` (a variant ran it and none flips it),
    ``"depends on: LABEL; ..."`` (the variants that flip it), or ``"no other reading run"``."""
    flipped = flips(default, variants)
    ran = {(r.claim, r.measure, r.labeller) for board in variants.values()
           for r in board.itertuples(index=False) if r.verdict != "not run"}
    texts = []
    for row in default.itertuples(index=False):
        key = (row.claim, row.measure, row.labeller)
        by = flipped.loc[(flipped["claim"] == row.claim) & (flipped["measure"] == row.measure)
                         & (flipped["labeller"] == row.labeller), "reading"].tolist()
        texts.append(f"depends on: {'; '.join(by)}" if by else
                     "every reading tried" if key in ran else "no other reading run")
    return pd.Series(texts, index=default.index, name="readings")


def to_markdown(flipped: pd.DataFrame, variants: list[str]) -> str:
    """The flips as one markdown table, with the readings tried and a tally."""
    lines = [f"Readings tried beside the defaults: {', '.join(f'`{v}`' for v in variants) or 'none'}.", "",
             "| reading | section | claim | measure | labeller | default | under the reading | measured reason |",
             "|---|---|---|---|---|---|---|---|"]
    for row in flipped.itertuples(index=False):
        lines.append("| " + " | ".join([f"`{row[0]}`", *map(str, row[1:])]) + " |")
    counts = flipped["reading"].value_counts()
    tally = "; ".join(f"`{v}` flips {counts.get(v, 0)}" for v in variants)
    return "\n".join([*lines, "", f"{len(flipped)} verdicts flipped: {tally or 'none'}.", ""])
