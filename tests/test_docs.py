"""The docs name only what exists: every ``pbrl-bench <command> --flag`` they quote is a flag of
that command's parser, and every repository path they quote in backticks is in the repository."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

import pbrl_bench
from pbrl_bench.run.cli import _parser

REPO = Path(__file__).resolve().parents[1]
DOCS = sorted([REPO / "README.md", *(REPO / "docs").glob("*.md"), REPO / "leaderboards" / "README.md",
               *(REPO / "plugins").rglob("*.md"), *(REPO / "examples").rglob("*.md")])
SPAN = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
"""Inline code: one backtick each side."""
FENCE = re.compile(r"^```.*?^```", re.S | re.M)
PATH = re.compile(r"[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*/?")
EXTENSIONS = {".py", ".md", ".yaml", ".yml", ".csv", ".json", ".toml", ".ini", ".html", ".png", ".npz", ".txt"}
PATH_ROOTS = ("", "pbrl_bench", "plugins")
"""Where a quoted path may start besides the doc's own folder: the repository, the core package
(``run/cli.py``) and the first-party plugins (``environments/sepsis.py``)."""
RUN_FOLDER = {"runs", "finished", "tune"}
"""First folders of paths in a run folder (``runs/NAME``, its ``finished/ID/`` and ``tune/``), not
in the repository; so is a path that starts with a placeholder (``DIR/index.html``)."""


def spans(text: str) -> list[tuple[int, str]]:
    """(line, text) of each inline code span outside fenced blocks."""
    text = FENCE.sub(lambda m: "\n" * m.group().count("\n"), text)
    return [(text.count("\n", 0, m.start()) + 1, m.group(1)) for m in SPAN.finditer(text)]


def command_lines(text: str) -> list[tuple[int, str]]:
    """(line, command) of each ``pbrl-bench`` or ``python benchmarks/`` command in a fenced block,
    with its continuation lines (after a backslash, or indented)."""
    found: list[tuple[int, str]] = []
    for block in FENCE.finditer(text):
        first = text.count("\n", 0, block.start()) + 2
        going = False
        for number, line in enumerate(block.group().split("\n")[1:-1], first):
            words = line.split()
            words = words[1:] if words[:1] == ["$"] else words
            if going and (line[:1].isspace() or found[-1][1].endswith("\\")):
                found[-1] = (found[-1][0], found[-1][1].rstrip("\\ ") + " " + line.strip())
            elif " ".join(words).startswith(("pbrl-bench ", "python benchmarks/")):
                found.append((number, " ".join(words)))
                going = True
            else:
                going = False
    return found


def commands() -> dict[str, set[str]]:
    """{command: its option strings}, ``datasets build`` as ``datasets``."""
    found: dict[str, set[str]] = {}

    def options(parser: argparse.ArgumentParser) -> set[str]:
        names = set(parser._option_string_actions)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for child in action.choices.values():
                    names |= options(child)
        return names

    (subparsers,) = (a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, parser in subparsers.choices.items():
        found[name] = options(parser)
    return found


def flags_of(path: Path) -> set[str]:
    """The ``--flags`` a benchmark script's own parser takes (its ``"--name"`` strings)."""
    return set(re.findall(r"[\"'](--[a-z][\w-]*)[\"']", path.read_text())) if path.is_file() else set()


FLAG = re.compile(r"(?<![\w-])--[a-z][\w-]*")


def flag_mentions(text: str, known: dict[str, set[str]]) -> list[tuple[int, str | None, str]]:
    """(line, owner, flag) for each ``--flag`` of a span: the owner is the command of a span that
    starts with ``pbrl-bench COMMAND`` or ``COMMAND --``, the script of ``python benchmarks/X.py``,
    or ``None`` for a span that starts with the flag (a flag of some command or script)."""
    found = []
    for line, span in spans(text) + command_lines(text):
        words = span.split() or [""]
        if words[0] == "pbrl-bench" and len(words) > 1 and words[1] in known:
            owner, rest = words[1], words[2:]
        elif words[0] == "python" and len(words) > 1 and words[1].startswith("benchmarks/"):
            owner, rest = words[1], words[2:]
        elif words[0] in known and len(words) > 1 and words[1].startswith("--"):
            owner, rest = words[0], words[1:]
        elif words[0].startswith("--"):
            owner, rest = None, words
        else:
            continue
        found += [(line, owner, flag) for flag in FLAG.findall(" ".join(rest))]
    return found


def wrong_flags(text: str) -> list[str]:
    """``line: what is wrong`` for each flag that its owner (or, unowned, every parser) lacks."""
    known = commands()
    scripts = {f"benchmarks/{p.name}": flags_of(p) for p in (REPO / "benchmarks").glob("*.py")}
    every = set().union(*known.values(), *scripts.values())
    wrong = []
    for line, owner, flag in flag_mentions(text, known):
        if owner is None and flag not in every:
            wrong.append(f"{line}: no command or benchmark takes {flag}")
        elif owner in known and flag not in known[owner]:
            wrong.append(f"{line}: pbrl-bench {owner} has no {flag}")
        elif owner is not None and owner not in known and flag not in scripts.get(owner, set()):
            wrong.append(f"{line}: {owner} has no {flag}")
    return wrong


def path_mentions(text: str) -> list[tuple[int, str]]:
    """(line, path) for each span that is a relative path with a folder: ``a/b.py`` or ``a/b/``."""
    found = []
    for line, span in spans(text):
        if "/" not in span or not PATH.fullmatch(span) or span.startswith(("./", "../")):
            continue
        first = span.split("/")[0]
        if first in RUN_FOLDER or first.isupper():
            continue
        if span.endswith("/") or Path(span).suffix in EXTENSIONS:
            found.append((line, span))
    return found


def exists(path: str, doc: Path) -> bool:
    return any((root / path).exists() for root in (doc.parent, *(REPO / r for r in PATH_ROOTS)))


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_flag_the_docs_name_is_in_its_commands_parser(doc):
    wrong = [f"{doc.relative_to(REPO)}:{problem}" for problem in wrong_flags(doc.read_text())]
    assert not wrong, "\n".join(wrong)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_every_path_the_docs_name_exists(doc):
    wrong = [f"{doc.relative_to(REPO)}:{line}: no {path}" for line, path in path_mentions(doc.read_text())
             if not exists(path, doc)]
    assert not wrong, "\n".join(wrong)


def test_the_docs_checks_see_flags_and_paths():
    """The checks above find what they look for, and refuse what does not exist."""
    block = "```\n$ pbrl-bench list --kind suite \\\n    --jsn\n```\n"
    assert command_lines(block) == [(2, "pbrl-bench list --kind suite --jsn")]
    assert wrong_flags(block) == ["2: pbrl-bench list has no --jsn"]
    text = ("Run `pbrl-bench run --suite smoke --dry-run`, or `elicit --labeler x`, `--seeds N`, `--sedes N`, "
            "`python benchmarks/td3bc_curve.py --speed --sped`; see `run/cli.py`, `docs/`, `run/clii.py`, "
            "not `runs/smoke/curves.csv` or `DIR/index.html`.")
    assert [(c, f) for _, c, f in flag_mentions(text, commands())] == [
        ("run", "--suite"), ("run", "--dry-run"), ("elicit", "--labeler"), (None, "--seeds"), (None, "--sedes"),
        ("benchmarks/td3bc_curve.py", "--speed"), ("benchmarks/td3bc_curve.py", "--sped")]
    assert wrong_flags(text) == ["1: pbrl-bench elicit has no --labeler", "1: no command or benchmark takes "
                                 "--sedes", "1: benchmarks/td3bc_curve.py has no --sped"]
    assert [p for _, p in path_mentions(text)] == ["run/cli.py", "docs/", "run/clii.py"]
    assert [exists(p, REPO / "README.md") for _, p in path_mentions(text)] == [True, True, False]


def test_the_readme_s_strategy_runs_a_trial_and_is_told_its_labels():
    """The README's twenty-line strategy, executed as written, runs a Star MDP trial and counts the
    answers it was told."""
    text = (REPO / "README.md").read_text()
    block = next(m.group() for m in FENCE.finditer(text) if "class RandomPairs" in m.group())
    namespace: dict = {}
    exec(compile(block.split("\n", 1)[1].rsplit("```", 1)[0], "README.md", "exec"), namespace)
    strategy = namespace["RandomPairs"]()
    curve = pbrl_bench.run_trial(dict(env="star-mdp", strategy="oprl-uniform", budget=6, batch_size=2),
                                 plugins={"strategy": lambda: strategy})
    assert curve["n_prefs"].max() == 6 and 0 < strategy.answered <= 6
    assert namespace["pbrl_bench_strategies"]() == {"my/random-pairs": namespace["RandomPairs"]}


def test_the_settings_table_of_the_environments_doc_is_the_code_s():
    """``docs/environments.md``'s table of settings per environment gives each environment's
    resolved batch size, ``λ_T``, ``λ_R``, reward model and labeller (it once drifted: MiniGrid's ``λ_T``)."""
    from pbrl_bench.api import registry
    from pbrl_bench.experiment.defaults import setting

    text = (REPO / "docs" / "environments.md").read_text()
    row = r"^\| `([a-z-]+)` \| (\d+)[^|]* \| ([\d.]+) \| ([\d.]+) \| `(\w+)` \| `([\w-]+)` \|"
    rows = re.findall(row, text, re.M)
    assert {name for name, *_ in rows} == set(pbrl_bench.environments())
    for name, batch, lambda_t, lambda_r, reward_model, labeller in rows:
        env = registry.environment(name)
        assert (setting("batch_size", None, env), setting("lambda_T", None, env), setting("lambda_R", None, env),
                setting("reward_model", None, env), setting("labeller", None, env)) == \
            (int(batch), float(lambda_t), float(lambda_r), reward_model, labeller), name
