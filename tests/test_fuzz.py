"""Fuzzed input (hypothesis): suite YAML, CLI arguments and ``strategy_params`` a constructor
rejects end in exit 2 and one line, never a traceback, and leave no run folder.

The CLI runs in-process with the Ray run replaced by a sentinel, so a case that passes every check
is counted as accepted instead of being run.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from collections import Counter
from pathlib import Path
from unittest import mock

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pbrl_bench.api import registry
from pbrl_bench.run import cli

CASES: Counter[str] = Counter()
"""Cases tried per test and outcome (printed by ``pytest -s``)."""
FUZZ = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
GOOD = {"name": "fuzzed", "seeds": 1, "strategies": ["oprl-uniform"],
        "experiments": [{"env": "star-mdp", "budget": 4}]}
FIELDS = ["name", "description", "seeds", "strategies", "experiments", "env", "budget", "dataset", "labeller",
          "learner", "batch_size", "lambda_T", "lambda_R", "transition_model", "reward_model", "eval_every",
          "strategy_params", "labeller_params", "learner_params", "seed", "kind", "strategy"]


class Accepted(Exception):
    """Raised in place of the Ray run: the input passed every check."""


def cli_outcome(argv: list[str], output: Path | None = None) -> str:
    """Run the CLI in-process; return ``"accepted"``, ``"ok"`` (exit 0) or ``"refused"`` (exit 2 with
    one ``pbrl-bench: error`` line); anything else fails the test."""
    err, out = io.StringIO(), io.StringIO()

    def accept(*args, **kwargs):
        raise Accepted

    with (mock.patch("pbrl_bench.run.runner.run_trials", accept),
          mock.patch("pbrl_bench.run.runner.prepare_datasets", accept),
          mock.patch("pbrl_bench.experiment.datasets.ensure_dataset", accept),
          contextlib.redirect_stderr(err), contextlib.redirect_stdout(out)):
        try:
            status = cli.main(argv)
        except Accepted:
            assert output is None or not output.exists(), "a folder was made before the checks ended"
            return "accepted"
    lines = err.getvalue().splitlines()
    if status == 0:
        return "ok"
    assert status == 2, (argv, status, err.getvalue())
    assert len(lines) == 1 and lines[0].startswith("pbrl-bench: error: "), (argv, err.getvalue())
    assert "Traceback" not in err.getvalue()
    assert output is None or not output.exists(), "a refused run left a folder"
    return "refused"


def run_suite_text(text: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        path, output = Path(tmp) / "suite.yaml", Path(tmp) / "out"
        path.write_text(text)
        return cli_outcome(["run", "--suite", str(path), "--output", str(output)], output)


scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from(["star-mdp", "gridworld", "oprl-uniform", "paper", "size-3", "linear", "-1", "1e9"]),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=8) | st.sampled_from(FIELDS), inner, max_size=3),
), max_leaves=12)


NEST = "NESTED-HERE"
"""Placeholder replaced by a deeply nested flow list after dumping (the dumper itself recurses)."""


@st.composite
def mutated_suites(draw) -> str:
    """The good suite with fields dropped, replaced by any value, added, or nested deeply."""
    suite = {**GOOD, "experiments": [dict(GOOD["experiments"][0])]}
    depth = draw(st.integers(10, 400))
    for _ in range(draw(st.integers(1, 4))):
        experiments = suite.get("experiments")
        inner = isinstance(experiments, list) and experiments and isinstance(experiments[0], dict)
        where = experiments[0] if inner and draw(st.booleans()) else suite
        key = draw(st.sampled_from(FIELDS) | st.text(min_size=1, max_size=8))
        action = draw(st.sampled_from(["drop", "set", "set", "nest"]))
        if action == "drop":
            where.pop(key, None)
        elif action == "set":
            where[key] = draw(values)
        else:
            where[key] = NEST
    return yaml.safe_dump(suite, allow_unicode=True).replace(NEST, "[" * depth + "1" + "]" * depth)


@FUZZ
@given(mutated_suites())
def test_fuzzed_suite_yaml(text):
    CASES["suite yaml", run_suite_text(text)] += 1


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=200))
def test_fuzzed_suite_bytes(text):
    """Not even YAML: any text, including unbalanced brackets, tabs and tags."""
    outcome = run_suite_text(text)
    assert outcome != "accepted"
    CASES["suite text", outcome] += 1


def test_deep_nesting_and_bad_encoding_are_one_line():
    for text in ["experiments: " + "[" * 100_000, "name: " + "{a: " * 5000 + "1" + "}" * 5000]:
        assert run_suite_text(text) == "refused"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "latin1.yaml"
        path.write_bytes("name: caf\xe9\n".encode("latin-1"))
        assert cli_outcome(["run", "--suite", str(path)]) == "refused"


TOKENS = ["run", "list", "datasets", "build", "leaderboard", "--suite", "smoke", "--env", "star-mdp", "--strategy",
          "oprl-uniform", "--seeds", "--budget", "--labeller", "--workers", "--epsilon", "--resume", "--json",
          "--kind", "--seed", "--budgets", "--out", "--output", "paper", "size-3", "0", "-1", "2", "1e3", "nan",
          "inf", "999999999999999999999", "²", "--", "-", "/nonexistent/x", "environment"]
argument_lists = st.lists(st.sampled_from(TOKENS) | st.text(
    st.characters(exclude_characters="\x00", exclude_categories=["Cs"]), max_size=10), max_size=8)


@FUZZ
@given(argument_lists)
def test_fuzzed_cli_arguments(argv):
    if "--help" in argv or "-h" in argv:
        return
    with tempfile.TemporaryDirectory() as tmp:
        output = Path(tmp) / "out"
        CASES["cli", cli_outcome([*argv, "--output", str(output)] if argv[:1] == ["run"] else argv,
                                 output)] += 1


param_values = st.one_of(st.integers(-5, 5), st.floats(allow_nan=True), st.text(max_size=5), st.none(),
                         st.lists(st.integers(), max_size=2))
param_dicts = st.dictionaries(st.sampled_from(["pool_size", "n_rollouts", "beta", "ties", "x", "seed", "horizon"])
                              | st.from_regex(r"[a-z_][a-z0-9_]{0,6}", fullmatch=True), param_values, max_size=3)


def rejects(kind: str, name: str, params: dict) -> bool:
    try:
        registry.get(kind, name).factory(**params)
    except Exception:
        return True
    return False


@FUZZ
@given(st.sampled_from([("strategy", "oprl-uniform"), ("strategy", "sim-oprl"), ("strategy", "pbop"),
                        ("labeller", "bradley-terry"), ("labeller", "deterministic")]), param_dicts)
def test_fuzzed_params_a_constructor_rejects(plugin, params):
    kind, name = plugin
    if not rejects(kind, name, params):
        CASES["params", "constructor accepts"] += 1
        return
    suite = {**GOOD, "experiments": [{"env": "star-mdp", "budget": 4, f"{kind}_params": params,
                                      **({"strategies": [name]} if kind == "strategy" else {"labeller": name})}]}
    outcome = run_suite_text(yaml.safe_dump(suite))
    assert outcome == "refused", (plugin, params)
    CASES["params", outcome] += 1


def test_print_case_counts():
    """Run last (file order): the tally of every fuzz test above, for the fault table of docs/reference.md."""
    for (test, outcome), n in sorted(CASES.items()):
        print(f"{test:12s} {outcome:20s} {n}")
    assert sum(CASES.values()) > 0 or not CASES


@pytest.mark.parametrize("argv", [["list", "\x0c"], ["run", "--suite", "a\nb"], ["list", "--kind", "\u2028"]])
def test_an_error_naming_a_control_character_is_still_one_line(argv):
    assert cli_outcome(argv) == "refused"  # a form feed, a newline or a line separator typed in an argument
