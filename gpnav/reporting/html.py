"""HTML and Markdown renderings of a report's sections.

The HTML is one self-contained file: figures are embedded as ``data:image/png;base64`` images and
the style sheet is inline, so it opens offline (the flip-book is an embedded GIF). The Markdown
links the images in ``figures/``.
"""

from __future__ import annotations

import base64
import html
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

from gpnav import __version__
from gpnav.reporting.runs import RunSet
from gpnav.reporting.tables import Table, to_markdown

if TYPE_CHECKING:
    from gpnav.reporting.builder import Section

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; color: #222;
       padding: 0 1em; }
h1 { border-bottom: 2px solid #444; } h2 { margin-top: 2em; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #eee; } td:nth-child(-n+4) { text-align: left; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption, .caption { font-size: 0.88em; color: #555; }
.notes { background: #fff8e1; border-left: 4px solid #f0b400; padding: 0.4em 1em; }
.findings { background: #eef5ff; border-left: 4px solid #1f4e9c; padding: 0.4em 1em; }
code { background: #f3f3f3; padding: 0 0.2em; }
"""


def _run_rows(runs: RunSet) -> list[tuple[str, str, str, str]]:
    """(folder, kind, what, gpnav version) for every run."""
    rows = []
    for t in runs.trials:
        what = f"env {t.env}, task {t.task}, {len(t.rows)} trial(s)"
        rows.append((str(t.path), "trial", what, str(t.summary.get("gpnav_version", "?"))))
    for m in runs.maps:
        what = f"{len(m.frame_paths)} frame(s) from {m.summary.get('input', '?')}"
        if m.plan_paths:
            what += f", {len(m.plan_paths)} per-frame plan(s)"
        rows.append((str(m.path), "map", what, str(m.summary.get("gpnav_version", "?"))))
    for p in runs.plans:
        what = f"status {p.plan.get('status', '?')}"
        rows.append((str(p.path), "plan", what, str(p.plan.get("gpnav_version", "?"))))
    return rows


def _html_table(table: Table) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
    body = []
    for row, bold in zip(table.cells, table.bold, strict=True):
        cells = "".join(
            f"<td><b>{html.escape(c)}</b></td>" if b else f"<td>{html.escape(c)}</td>"
            for c, b in zip(row, bold, strict=True)
        )
        body.append(f"<tr>{cells}</tr>")
    return (
        f"<h3>{html.escape(table.title)}</h3><table><thead><tr>{head}</tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table>"
        f"<p class='caption'>{html.escape(table.caption)} Files: <code>tables/{table.name}"
        ".csv|.md|.tex</code></p>"
    )


def render_html(sections: list[Section], runs: RunSet, paths: list[Path]) -> str:
    """The whole report as one self-contained HTML page."""
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>gpnav report</title><style>{CSS}</style></head><body>",
        "<h1>gpnav report</h1>",
        f"<p>gpnav {html.escape(__version__)}, built {stamp} from {len(paths)} run folder(s).</p>",
        "<table><thead><tr><th>folder</th><th>kind</th><th>contents</th><th>gpnav</th></tr>"
        "</thead><tbody>",
    ]
    for row in _run_rows(runs):
        parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>")
    parts.append("</tbody></table>")
    for s in sections:
        parts.append(f"<h2>{html.escape(s.title)}</h2>")
        parts += [_html_table(t) for t in s.tables]
        if s.findings:
            items = "".join(f"<li>{html.escape(n)}</li>" for n in s.findings)
            parts.append(
                f"<div class='findings'><b>What the trials support</b><ul>{items}</ul></div>"
            )
        for f in s.figures:
            data = base64.b64encode(f.png).decode("ascii")
            parts.append(
                f"<figure><img alt='{html.escape(f.title)}' "
                f"src='data:image/{f.suffix};base64,{data}'>"
                f"<figcaption><b>{html.escape(f.title)}.</b> {html.escape(f.caption)} "
                f"Files: <code>figures/{f.name}.{f.files}</code></figcaption></figure>"
            )
        if s.notes:
            items = "".join(f"<li>{html.escape(n)}</li>" for n in s.notes)
            parts.append(f"<div class='notes'><b>Skipped</b><ul>{items}</ul></div>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def render_markdown(sections: list[Section], runs: RunSet, paths: list[Path]) -> str:
    """The report as Markdown, with figures linked from ``figures/``."""
    lines = [
        "# gpnav report",
        "",
        f"gpnav {__version__}, from {len(paths)} run folder(s).",
        "",
        "| folder | kind | contents | gpnav |",
        "|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in _run_rows(runs)]
    for s in sections:
        lines += ["", f"## {s.title}", ""]
        for t in s.tables:
            lines += [f"### {t.title}", "", to_markdown(t), t.caption, ""]
        if s.findings:
            lines += ["What the trials support:", ""] + [f"- {n}" for n in s.findings] + [""]
        for f in s.figures:
            image = f"![{f.title}](figures/{f.name}.{f.suffix})"
            lines += [image, "", f"*{f.title}.* {f.caption}", ""]
        if s.notes:
            lines += ["Skipped:", ""] + [f"- {n}" for n in s.notes] + [""]
    return "\n".join(lines) + "\n"
