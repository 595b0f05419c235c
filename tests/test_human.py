"""A person answering in a terminal (``human-terminal``) through ``pbrl-bench elicit``: answers
kept as given, replayed on ``--resume`` without asking again."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from test_labellers import queries

import pbrl_bench
from pbrl_bench import PbrlBenchError
from pbrl_bench.api import registry
from pbrl_bench.run.cli import main

HUMAN = pbrl_bench.labellers()["human-terminal"]
STAR = registry.environment("star-mdp")  # the queries below are of state 0 throughout
ELICIT = ["elicit", "--env", "star-mdp", "--strategy", "oprl-uniform", "--labeller", "human-terminal",
          "--budget", "6", "--batch-size", "2"]


def ask(path, typed: str, q, budget=None):
    out = io.StringIO()
    human = HUMAN(answers=path, environment=STAR, budget=budget, stdin=io.StringIO(typed), stdout=out)
    labels = human.answer(q, np.random.default_rng(0))
    return labels, out.getvalue()


def test_keys_give_first_second_equal_skip_and_undo(tmp_path):
    q = queries(np.arange(4 * 2 * 3, dtype=float).reshape(4, 2, 3))
    labels, shown = ask(tmp_path / "answers.jsonl", "1\n?\n2\nu\n=\n2\ns\n", q, budget=9)
    assert np.array_equal(labels, [1.0, 0.5, 0.0, np.nan], equal_nan=True)
    assert "query 1 of 9; the strategy gives no reason" in shown and shown.count("query 2 of 9") == 2
    assert "unknown answer '?'" in shown
    lines = [json.loads(line) for line in (tmp_path / "answers.jsonl").read_text().splitlines()]
    assert [e["answer"] for e in lines] == ["first", "equal", "second", "skip"]


def test_the_terminal_shows_the_strategy_s_reason(tmp_path):
    q = queries(np.ones((1, 2, 2)))
    q = pbrl_bench.Queries(pbrl_bench.PreferencePairs(q.pairs.first, q.pairs.second, {"u_P": np.array([0.2314])}),
                           q.step_rewards, q.random_return, q.optimal_return)
    _, shown = ask(tmp_path / "a.jsonl", "1\n", q)
    assert "query 1; the strategy's reason for this pair: u_P = 0.231" in shown


def test_answers_on_file_are_replayed_not_asked(tmp_path):
    q = queries(np.ones((3, 2, 2)))
    ask(tmp_path / "a.jsonl", "2\n=\n", queries(np.ones((2, 2, 2))))
    labels, shown = ask(tmp_path / "a.jsonl", "1\n", q)  # two replayed, one asked
    assert labels.tolist() == [0.0, 0.5, 1.0] and shown.count("query ") == 1 and "query 3" in shown


def test_an_answer_given_to_other_trajectories_is_refused(tmp_path):
    q = queries(np.ones((1, 2, 2)))
    ask(tmp_path / "a.jsonl", "1\n", q)
    moved = pbrl_bench.Trajectories(q.pairs.first.observations + 1, q.pairs.first.actions, q.pairs.first.lengths,
                                    "simulated")
    other = pbrl_bench.Queries(pbrl_bench.PreferencePairs(moved, q.pairs.second), q.step_rewards, 0.0, 10.0)
    with pytest.raises(PbrlBenchError, match="answer 1 was given to other trajectories"):
        ask(tmp_path / "a.jsonl", "1\n", other)


def test_without_a_person_it_says_how_to_run_it():
    with pytest.raises(PbrlBenchError, match="run it with pbrl-bench elicit"):
        HUMAN().answer(queries(np.ones((1, 2, 2))), np.random.default_rng(0))


def test_elicit_stops_when_the_input_closes_and_resumes_without_asking_again(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    typed = ["1", "2", "s"]  # the first session answers three and is cut off
    monkeypatch.setattr("sys.stdin", io.StringIO("\n".join(typed) + "\n"))
    assert main([*ELICIT, "--output", str(out)]) == 2
    first = capsys.readouterr()
    assert first.err.strip().splitlines() == [
        "pbrl-bench: error: no answer to query 4: the input closed; rerun with --resume to go on from there"]
    assert main([*ELICIT, "--output", str(out)]) == 2  # answers on file: --resume is needed
    assert "already holds answers; pass --resume" in capsys.readouterr().err
    more = ["=", "2", "1"]
    monkeypatch.setattr("sys.stdin", io.StringIO("\n".join(more) + "\n"))
    assert main([*ELICIT, "--output", str(out), "--resume"]) == 0
    second = capsys.readouterr().out
    assert second.count("answer: 1 first") == 3 and "query 4 of 6" in second and "query 3 of 6" not in second
    log = [json.loads(line) for line in (out / "trial" / "queries.jsonl").read_text().splitlines()]
    assert [q["answer"] for q in log] == ["first", "second", "skip", "equal", "second", "first"]
    curve = (out / "curves.csv").read_text()
    assert "human-terminal" in curve and "pi-star" in curve and (out / "leaderboard.md").exists()
    assert (out / "elicit-star-mdp-paper.png").stat().st_size > 10_000


# --------------------------------------------------------------------------- the web page (labeller human)

def http(url: str, method: str = "GET") -> tuple[int, str]:
    import urllib.error
    import urllib.request

    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(urllib.request.Request(url, method=method), timeout=10) as response:
            return response.status, response.read().decode()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode()
    except urllib.error.URLError:
        return 0, "no connection"


def outward_address() -> str | None:
    """This host's address on its outward interface, when it has one (no packet is sent)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(("10.255.255.255", 1))
        except OSError:
            return None
        address = probe.getsockname()[0]
    return None if address.startswith("127.") else address


def test_the_page_takes_answers_by_token_on_loopback_only(tmp_path):
    pytest.importorskip("fastapi")
    pytest.importorskip("uvicorn")
    import socket
    import threading
    import time
    from urllib.parse import urlsplit

    urls: list[str] = []
    person = pbrl_bench.labellers()["human"](answers=tmp_path / "answers.jsonl", environment=STAR, budget=7,
                                             announce=urls.append)
    q = queries(np.arange(3 * 2 * 2, dtype=float).reshape(3, 2, 2))
    reasons = {"u_P": np.array([0.3, 0.2, 0.1])}
    q = pbrl_bench.Queries(pbrl_bench.PreferencePairs(q.pairs.first, q.pairs.second, reasons), q.step_rewards,
                           q.random_return, q.optimal_return)
    result: list[np.ndarray] = []
    trial = threading.Thread(target=lambda: result.append(person.answer(q, np.random.default_rng(0))))
    trial.start()
    try:
        for _ in range(100):
            if urls and http(urls[0].replace("/?", "/state?"))[0] == 200:
                break
            time.sleep(0.05)
        url = urls[0]
        base, token = url.split("/?token=")
        host, port = urlsplit(url).hostname, urlsplit(url).port
        assert host == "127.0.0.1" and len(token) >= 20
        assert http(f"{base}/")[0] == 403 and http(f"{base}/?token=wrong")[0] == 403
        assert http(f"{base}/answer/first", "POST")[0] == 403
        status, page = http(url)
        assert status == 200 and "Which trajectory is better?" in page
        state = json.loads(http(f"{base}/state?token={token}")[1])
        assert state["query"] == 1 and state["budget"] == 7 and state["pair"]["reasons"] == {"u_P": 0.3}
        assert state["pair"]["first"] == STAR.render_trajectory(np.zeros(3, int), np.zeros(2, int))
        for answer in ("1", "undo", "second", "=", "skip"):
            status, body = http(f"{base}/answer/{answer}?token={token}", "POST")
            assert status == 200, body
        assert http(f"{base}/answer/sideways?token={token}", "POST")[0] == 409
        outward = outward_address()
        if outward is not None:  # not reachable on any address but loopback
            with pytest.raises(OSError), socket.create_connection((outward, port), timeout=2):
                pass
        trial.join(timeout=10)
        assert result and np.array_equal(result[0], [0.0, 0.5, np.nan], equal_nan=True)
        answers = [json.loads(line)["answer"] for line in (tmp_path / "answers.jsonl").read_text().splitlines()]
        assert answers == ["second", "equal", "skip"]
    finally:
        person.close()
        trial.join(timeout=1)


def test_without_the_human_extra_the_page_names_it(monkeypatch):
    import builtins

    from pbrl_bench_plugins.labellers.web import HumanWeb

    real_import = builtins.__import__

    def no_server(name, *args, **kwargs):
        if name.split(".")[0] in ("fastapi", "uvicorn"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_server)
    with pytest.raises(PbrlBenchError, match=r"pip install 'pbrl-bench\[human\]'"):
        HumanWeb()._serve()
