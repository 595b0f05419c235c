"""The labelling page in a real headless browser: Debian's ``chromium`` driven by Playwright
for Python through its ``executable_path`` (no browser download). A person runs
``pbrl-bench elicit --labeller human``, answers by clicking and by keys, closes the page and
opens it again; the trial's labels are the answers given, in order, none asked twice.

Skipped, with the reason, where Playwright, FastAPI/uvicorn or a chromium executable is
missing (``PBRL_BENCH_CHROMIUM``, else ``chromium`` or ``chromium-browser`` on the PATH).
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import subprocess
import sys
import threading

import pytest

pytest.importorskip("fastapi", reason="the labelling page needs fastapi (extra 'human')")
pytest.importorskip("uvicorn", reason="the labelling page needs uvicorn (extra 'human')")
sync_api = pytest.importorskip("playwright.sync_api", reason="the browser test needs playwright (extra 'test')")

CHROMIUM = os.environ.get("PBRL_BENCH_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium executable (apt-get install chromium, "
                                                           "or set PBRL_BENCH_CHROMIUM)")

BUDGET = 8
WAIT_MS = 90_000  # for the trial to fit and select the next batch on a loaded machine


def elicit(output) -> tuple[subprocess.Popen, str, list[str]]:
    """Start ``pbrl-bench elicit --labeller human``; return it, the page's URL and the list its
    output lines go on being appended to."""
    command = [sys.executable, "-m", "pbrl_bench", "elicit", "--env", "star-mdp", "--strategy", "oprl-uncertainty",
               "--labeller", "human", "--budget", str(BUDGET), "--batch-size", "2", "--output", str(output)]
    process = subprocess.Popen(command, cwd=output.parent, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: queue.Queue[str] = queue.Queue()
    printed: list[str] = []

    def read() -> None:
        for line in process.stdout:  # type: ignore[union-attr]
            printed.append(line)
            lines.put(line)

    threading.Thread(target=read, daemon=True).start()
    while True:
        try:
            line = lines.get(timeout=120)
        except queue.Empty:
            process.kill()
            pytest.fail("elicit printed no URL in 120 s:\n" + "".join(printed))
        if line.startswith("answer the queries at "):
            return process, line.removeprefix("answer the queries at ").strip(), printed


def test_a_person_answers_in_chromium_closes_the_page_and_comes_back(tmp_path):
    output = tmp_path / "run"
    process, url, printed = elicit(output)
    shown: list[str] = []  # "query k of N" as the page showed it before each answer

    def answer(page, how: str, what: str) -> None:
        progress = page.locator("#progress")
        sync_api.expect(progress).to_have_text(f"query {len(shown) + 1} of {BUDGET}", timeout=WAIT_MS)
        shown.append(progress.inner_text())
        if how == "click":
            page.get_by_role("button", name=f"{what} (", exact=False).click()
        else:
            page.keyboard.press(what)

    given = ["first", "second", "equal", "skip", "second", "first", "equal", "first"]
    try:
        with sync_api.sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True)
            page = browser.new_page(viewport={"width": 1100, "height": 800})
            page.goto(url)
            sync_api.expect(page.locator("#reason")).to_contain_text("u_P = ", timeout=WAIT_MS)
            for what in given[:4]:
                answer(page, "click", what)
            page.close()  # the person closes the page after 4 answers ...

            page = browser.new_page(viewport={"width": 1100, "height": 800})
            page.goto(url)  # ... and opens it again: the next query, not one already answered
            answer(page, "click", "first")
            page.keyboard.press("u")  # undo the answer just given (same batch)
            shown.pop()
            answer(page, "click", "second")
            answer(page, "click", "first")
            sync_api.expect(page.locator("#progress")).to_have_text(f"query 7 of {BUDGET}", timeout=WAIT_MS)
            sync_api.expect(page.locator("#first .chip").first).to_be_visible()  # Star MDP's states
            page.screenshot(path=tmp_path / "page.png")
            answer(page, "key", "=")
            answer(page, "key", "1")
            browser.close()
        assert process.wait(timeout=300) == 0, "".join(printed)
    finally:
        if process.poll() is None:
            process.kill()
    assert shown == [f"query {k} of {BUDGET}" for k in range(1, BUDGET + 1)]  # none asked twice
    log = [json.loads(line) for line in (output / "trial" / "queries.jsonl").read_text().splitlines()]
    assert [q["answer"] for q in log] == given
    assert all(q["reasons"]["u_P"] >= 0 for q in log)
    answers = [json.loads(line)["answer"] for line in (output / "answers.jsonl").read_text().splitlines()]
    assert answers == given
    assert (tmp_path / "page.png").stat().st_size > 10_000 and (output / "leaderboard.md").exists()
