"""``pbrl-bench report``: one self-contained HTML page of a board, parsed here, and loaded in
headless Chromium where one is installed (``PBRL_BENCH_CHROMIUM``, else ``chromium`` or
``chromium-browser`` on the PATH; skipped otherwise)."""

from __future__ import annotations

import base64
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest

from pbrl_bench.run.cli import main

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("PBRL_BENCH_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


def _curve(strategy: str, seed: int, scores: list[float]) -> pd.DataFrame:
    return pd.DataFrame({
        "env": "star-mdp", "dataset": "paper", "strategy": strategy, "labeller": "bradley-terry",
        "learner": "tabular-dp", "seed": seed, "online": False, "n_prefs": [4 * i for i in range(len(scores))],
        "score": scores, "value": scores, "stderr": 0.0, "trial_id": f"{strategy}-{seed}"})


@pytest.fixture
def run(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    frames = [_curve("a", s, [0, 50 + s, 90]) for s in range(5)]
    frames += [_curve("b", s, [0, 10, 40 + s]) for s in range(5)]
    frames += [_curve(name, s, [score]) for s in range(5)
               for name, score in (("pi-star", 100.0), ("pi-star-offline", 95.0), ("random", 0.0))]
    pd.concat(frames, ignore_index=True).to_csv(folder / "curves.csv", index=False)
    return folder


class _Page(HTMLParser):
    """The tags, image sources and external references of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.images: list[str] = []
        self.external: list[str] = []
        self.cells: list[str] = []
        self._in_cell = False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        values = dict(attrs)
        if tag == "img":
            self.images.append(values.get("src") or "")
        if tag in ("link", "script") or (tag == "img" and not (values.get("src") or "").startswith("data:")):
            self.external.append(f"{tag} {values}")
        self._in_cell = self._in_cell or tag in ("td", "th")

    def handle_data(self, data):
        if self._in_cell and data.strip():
            self.cells.append(data.strip())

    def handle_endtag(self, tag):
        self._in_cell = self._in_cell and tag not in ("td", "th")


def test_the_page_holds_the_tables_and_embeds_every_plot(run, tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["report", str(run), "--out", str(out)]) == 0
    assert "index.html: 1 boards, 2 plots" in capsys.readouterr().out
    text = (out / "index.html").read_text(encoding="utf-8")
    page = _Page()
    page.feed(text)
    assert page.external == []  # nothing to fetch: it opens offline
    assert page.tags.count("table") >= 3  # the leaderboard, the paired comparisons, the aggregates
    assert "a" in page.cells and "IQM [95% CI]" in page.cells and "|---" not in text
    assert len(page.images) == 2  # the curves with their bands, the performance profiles
    for src in page.images:
        assert base64.b64decode(src.removeprefix("data:image/png;base64,"))[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_baselines_run_shows_its_board_with_its_verdicts(run, tmp_path):
    own = tmp_path / "mine"
    own.mkdir()
    shutil.copy(REPO / "leaderboards" / "paper-tabular-star-mdp-paper.png", own / "board-star-mdp-paper.png")
    (own / "board.md").write_text("# a against results/x\n\n| baseline | verdict |\n|---|---|\n| b | **ahead** |\n"
                                  "\n![curves](board-star-mdp-paper.png)\n")
    out = tmp_path / "report"
    assert main(["report", str(own), str(run), "--out", str(out)]) == 0
    page = _Page()
    page.feed((out / "index.html").read_text(encoding="utf-8"))
    assert "ahead" in page.cells and page.tags.index("h1") < page.tags.index("table")
    assert page.tags.count("h1") == 2  # its board, then the leaderboard of the other folder
    assert len(page.images) == 3 and all(src.startswith("data:image/png;base64,") for src in page.images)


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium executable (apt-get install chromium, or set "
                                             "PBRL_BENCH_CHROMIUM)")
def test_the_page_renders_its_tables_and_images_in_headless_chromium(run, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api", reason="the test needs playwright (extra 'test')")
    out = tmp_path / "report"
    assert main(["report", str(run), "--out", str(out)]) == 0
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True,
                                             args=["--no-sandbox"] if os.geteuid() == 0 else [])
        page = browser.new_page()
        page.route("**/*", lambda route: route.abort() if not route.request.url.startswith(("file:", "data:"))
                   else route.continue_())  # offline: any fetch from the network fails
        page.goto((out / "index.html").as_uri())
        assert page.locator("table").count() >= 3
        assert page.locator("table").first.locator("tr").count() >= 3
        widths = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.complete ? i.naturalWidth : 0)")
        assert len(widths) == 2 and all(width > 100 for width in widths)
        browser.close()
