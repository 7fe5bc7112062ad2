"""A report as a document: a list of blocks (headings, paragraphs, notices, tables, figures,
lists), rendered as a self-contained HTML page or as Markdown.

The analysis report (report.html, report.md) and the sweep report (report.html) are both built
as blocks here. HTML is self-contained: inline CSS, figures inlined as base64 PNG, it opens
offline in any browser; Markdown links the figures from ``figures/``.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .figure_file import FigureFile


@dataclass(frozen=True)
class Block:
    kind: str  # heading | paragraph | notice | table | figure | items
    text: str = ""
    level: int = 2
    header: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()
    figure: FigureFile | None = None


def render_html(blocks: Sequence[Block], title: str) -> str:
    """The blocks as one self-contained HTML page titled ``title``."""
    body = [_html_block(b) for b in blocks]
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


def render_markdown(blocks: Sequence[Block], root: Path) -> str:
    """The blocks as Markdown, the figures linked relative to ``root``."""
    return "\n\n".join(_md_block(b, root) for b in blocks) + "\n"


def _html_block(block: Block) -> str:
    text = html.escape(block.text)
    if block.kind == "heading":
        return f"<h{block.level}>{text}</h{block.level}>"
    if block.kind == "paragraph":
        return f"<p>{text}</p>"
    if block.kind == "notice":
        return f'<p class="notice">{text}</p>'
    if block.kind == "items":
        items = "".join(f"<li>{html.escape(line)}</li>" for line in block.text.splitlines())
        return f"<ul>{items}</ul>"
    if block.kind == "table":
        head = "".join(f"<th>{html.escape(h)}</th>" for h in block.header)
        rows = "".join(
            "<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in row) + "</tr>"
            for row in block.rows
        )
        return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
    figure = block.figure
    if figure is None:
        return ""
    data = base64.b64encode(figure.png.read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{html.escape(figure.title)}" '
        f'src="data:image/png;base64,{data}"><figcaption><b>Figure {block.level}. '
        f"{html.escape(figure.title)}.</b> {html.escape(figure.caption)} "
        f"Files: figures/{html.escape(figure.png.name)}, "
        f"figures/{html.escape(figure.svg.name)}.</figcaption></figure>"
    )


def _md_block(block: Block, root: Path) -> str:
    if block.kind == "heading":
        return "#" * block.level + " " + block.text
    if block.kind == "paragraph":
        return block.text
    if block.kind == "notice":
        return f"> **{block.text}**"
    if block.kind == "items":
        return "\n".join(f"- {line}" for line in block.text.splitlines())
    if block.kind == "table":
        lines = [
            "| " + " | ".join(block.header) + " |",
            "|" + "|".join("---" for _ in block.header) + "|",
        ]
        lines += [
            "| " + " | ".join(v.replace("|", "\\|") for v in row) + " |" for row in block.rows
        ]
        return "\n".join(lines)
    figure = block.figure
    if figure is None:
        return ""
    link = figure.png.relative_to(root).as_posix()
    return (
        f"![{figure.title}]({link})\n\n**Figure {block.level}. {figure.title}.** "
        f"{figure.caption} (SVG: {figure.svg.relative_to(root).as_posix()})"
    )


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em}h2{font-size:1.3em;border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:1.8em}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:left}th{background:#f3f3f3}
tbody tr:nth-child(even){background:#fafafa}
figure{margin:1.5em 0}figure img{max-width:100%;height:auto}
figcaption{font-size:.9em;color:#444;margin-top:.4em}
.notice{background:#fff3cd;border:1px solid #e0b000;padding:.6em .8em;font-weight:600}
"""
