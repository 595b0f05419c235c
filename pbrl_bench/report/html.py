"""A board as one self-contained HTML page (``pbrl-bench report``): its markdown rendered to HTML
with markdown-it-py (CommonMark and tables), every PNG it shows embedded as a base64 ``data:`` URI,
and the style inline, so the page opens offline and travels as one file."""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

from markdown_it import MarkdownIt

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1400px; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
tr:nth-child(even) td { background: #fafafa; }
img { max-width: 100%; margin: 0.5em 0; border: 1px solid #eee; }
code { background: #f4f4f4; padding: 0 0.2em; }
h1 { border-bottom: 2px solid #444; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
nav { font-size: 0.9em; } nav li { margin: 0.1em 0; }
"""
_IMAGE = re.compile(r'<img src="([^"]+)"')


def _embedded(body: str, folder: Path) -> str:
    """``body`` with each ``<img src="NAME.png">`` of a file in ``folder`` made a data URI (others kept)."""
    def inline(match: re.Match[str]) -> str:
        path = folder / html.unescape(match.group(1))
        if path.suffix != ".png" or not path.is_file():
            return match.group(0)
        return f'<img src="data:image/png;base64,{base64.b64encode(path.read_bytes()).decode("ascii")}"'

    return _IMAGE.sub(inline, body)


def page(title: str, sections: list[tuple[str, Path]]) -> str:
    """The HTML page of ``sections``, each (markdown, the folder its images are in), under a list
    of the sections' headings."""
    render = MarkdownIt("commonmark", {"html": False}).enable("table")
    bodies = [_embedded(render.render(text), folder) for text, folder in sections]
    heads = [re.search(r"<h1>(.*?)</h1>", body) for body in bodies]
    contents = "".join(f"<li>{head.group(1)}</li>" for head in heads if head)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>"
            f"<nav><strong>{html.escape(title)}</strong><ul>{contents}</ul></nav>"
            + "\n".join(f"<section>{body}</section>" for body in bodies) + "</body></html>\n")
