"""Pictures of trajectories for a person to judge: HTML fragments, with inline SVG, that the
labelling page (``pbrl-bench elicit --labeller human``) shows for each trajectory.

:meth:`Environment.render_trajectory <pbrl_bench.Environment.render_trajectory>` returns one;
these helpers build the common kinds (standard library and numpy only). Every text that
comes from data is escaped here, so a fragment made of them is safe to insert in a page.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from html import escape
from typing import Any

import numpy as np

Cell = tuple[int, int]
"""(row, column) of a grid cell, row 0 at the top."""


def html_table(header: Sequence[str], rows: Iterable[Sequence[Any]], marked: Iterable[Cell] = ()) -> str:
    """An HTML table: ``header`` (C,) and rows of C values (shown with ``str``); the cells
    ``marked`` (row index, column index) get class ``marked`` (the page shows them in red)."""
    flagged = set(marked)
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f'<td{" class=marked" if (i, j) in flagged else ""}>{escape(str(v))}</td>'
                         for j, v in enumerate(row)) + "</tr>"
        for i, row in enumerate(rows))
    return f"<table><tr>{head}</tr>{body}</table>"


def trajectory_table(observations: np.ndarray, actions: np.ndarray, describe: Callable[[Any], str],
                     action_name: Callable[[Any], str] | None = None) -> str:
    """The generic picture: one row per step with the state as ``describe`` renders it and the
    action taken there (as ``action_name`` names it; default its value). observations:
    (n+1, *obs_shape); actions: (n, *act_shape)."""
    name = action_name or (lambda a: str(np.asarray(a).tolist()))
    n = len(actions)
    rows = [(t, describe(observations[t]), name(actions[t]) if t < n else "(end)") for t in range(n + 1)]
    return html_table(("step", "state", "action"), rows)


def steps_table(observations: np.ndarray, actions: np.ndarray, describe: Callable[[Any], str],
                action_name: Callable[[Any], str] | None = None) -> str:
    """:func:`trajectory_table` folded away under a "steps" summary (below a picture)."""
    steps = trajectory_table(observations, actions, describe, action_name)
    return f"<details><summary>steps</summary>{steps}</details>"


def grid_svg(n_rows: int, n_cols: int, path: Sequence[Cell], fills: Mapping[Cell, str] | None = None,
             labels: Mapping[Cell, str] | None = None, walled: Iterable[Cell] = (),
             numbers: bool = True) -> str:
    """A grid with a path: ``path`` the cells visited, in order (a circle at the start, a square
    at the end, a line between); ``fills`` colours cells (CSS colours), ``labels`` writes a text
    in a cell's corner, ``walled`` cells get a thick border. ``numbers``: write in each visited
    cell the steps at which it was visited (small grids)."""
    size = max(12, min(48, 384 // max(n_rows, n_cols)))
    width, height = n_cols * size, n_rows * size
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width + 2}" height="{height + 2}" '
             f'viewBox="-1 -1 {width + 2} {height + 2}" role="img">']
    fills, labels = fills or {}, labels or {}
    for r in range(n_rows):
        for c in range(n_cols):
            fill = escape(fills.get((r, c), "#fff"))
            parts.append(f'<rect x="{c * size}" y="{r * size}" width="{size}" height="{size}" '
                         f'fill="{fill}" stroke="#ccc"/>')
    for r, c in walled:
        parts.append(f'<rect x="{c * size}" y="{r * size}" width="{size}" height="{size}" fill="none" '
                     f'stroke="#333" stroke-width="4"/>')
    for (r, c), text in labels.items():
        parts.append(f'<text x="{c * size + 3}" y="{r * size + 12}" font-size="11" fill="#333">'
                     f'{escape(text)}</text>')

    def centre(cell: Cell) -> tuple[float, float]:
        return cell[1] * size + size / 2, cell[0] * size + size / 2

    points = " ".join(f"{x:g},{y:g}" for x, y in map(centre, path))
    parts.append(f'<polyline points="{points}" fill="none" stroke="#1f5fbf" stroke-width="3" '
                 'stroke-linejoin="round" opacity="0.8"/>')
    x0, y0 = centre(path[0])
    parts.append(f'<circle cx="{x0:g}" cy="{y0:g}" r="{size / 5:g}" fill="#1f5fbf"><title>start</title></circle>')
    x1, y1 = centre(path[-1])
    half = size / 5
    parts.append(f'<rect x="{x1 - half:g}" y="{y1 - half:g}" width="{2 * half:g}" height="{2 * half:g}" '
                 'fill="#111"><title>end</title></rect>')
    if numbers:
        visits: dict[Cell, list[int]] = {}
        for t, cell in enumerate(path):
            visits.setdefault(cell, []).append(t)
        for (r, c), ts in visits.items():
            parts.append(f'<text x="{(c + 1) * size - 3}" y="{(r + 1) * size - 4}" font-size="10" '
                         f'text-anchor="end" fill="#1f5fbf">{",".join(map(str, ts))}</text>')
    parts.append("</svg>")
    return "".join(parts)


def line_plot_svg(values: Sequence[float], title: str, unit: str = "") -> str:
    """A line plot of ``values`` (one per step) against the step, with its range and mean."""
    v = np.asarray(values, dtype=float)
    width, height, pad = 384, 150, 28
    low, high = min(float(v.min()), 0.0), max(float(v.max()), 0.0)
    span = high - low or 1.0

    def y(value: float) -> float:
        return pad / 2 + (high - value) / span * (height - pad)

    def x(t: int) -> float:
        return pad + t / max(len(v) - 1, 1) * (width - pad - 4)

    points = " ".join(f"{x(t):.1f},{y(value):.1f}" for t, value in enumerate(v))
    suffix = f" {unit}" if unit else ""
    return "".join([
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" role="img">',
        f'<line x1="{pad}" x2="{width - 4}" y1="{y(0):.1f}" y2="{y(0):.1f}" stroke="#999"/>',
        f'<line x1="{pad}" x2="{pad}" y1="{pad / 2}" y2="{height - pad / 2}" stroke="#999"/>',
        f'<polyline points="{points}" fill="none" stroke="#1f5fbf" stroke-width="1.5"/>',
        f'<text x="{pad + 4}" y="{pad / 2 + 10}" font-size="11">{escape(title)}: mean {v.mean():+.2f}{suffix}, '
        f'range [{v.min():+.2f}, {v.max():+.2f}]</text>',
        f'<text x="{pad - 3}" y="{y(high) + 4:.1f}" font-size="10" text-anchor="end">{high:.3g}</text>',
        f'<text x="{pad - 3}" y="{y(low):.1f}" font-size="10" text-anchor="end">{low:.3g}</text>',
        f'<text x="{width - 4}" y="{height - 2}" font-size="10" text-anchor="end">step {len(v) - 1}</text>',
        "</svg>",
    ])


def state_chips(labels: Sequence[str], colours: Sequence[str]) -> str:
    """A sequence of labelled boxes joined by arrows (e.g. the states visited)."""
    boxes = [f'<span class="chip" style="background:{escape(colour)}">{escape(label)}</span>'
             for label, colour in zip(labels, colours)]
    return f'<div class="chips">{" &rarr; ".join(boxes)}</div>'
