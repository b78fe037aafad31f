"""The report as a list of blocks, rendered twice: Markdown and HTML with the same content.

Writing the report once as data (headings, paragraphs, tables, figures, code, notes) and
rendering it two ways is what keeps ``report.md`` and ``report.html`` from drifting apart.
Paragraph text may use three bits of Markdown, ``code``, **bold** and *italics*; the HTML
renderer translates exactly those after escaping everything else.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field


@dataclass
class Heading:
    text: str
    level: int = 2


@dataclass
class Para:
    text: str


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]
    caption: str = ""


@dataclass
class Figure:
    path: str  # relative to the report folder
    caption: str


@dataclass
class Code:
    text: str
    language: str = ""


@dataclass
class Notes:
    items: list[str] = field(default_factory=list)
    title: str = "Note"


Block = Heading | Para | Table | Figure | Code | Notes


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: list[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"{'#' * b.level} {b.text}")
        elif isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Table):
            lines = ["| " + " | ".join(_md_cell(h) for h in b.header) + " |",
                     "|" + "|".join("---" for _ in b.header) + "|"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            if b.caption:
                lines.append(f"\n*{b.caption}*")
            out.append("\n".join(lines))
        elif isinstance(b, Figure):
            out.append(f"![{b.caption}]({b.path})\n\n*{b.caption}*")
        elif isinstance(b, Code):
            out.append(f"```{b.language}\n{b.text.rstrip()}\n```")
        elif isinstance(b, Notes):
            out.append("\n".join([f"> **{b.title}**", ">"] + [f"> - {i}" for i in b.items]))
    return "\n\n".join(out) + "\n"


_INLINE = [(re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
           (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
           (re.compile(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])"), r"<em>\1</em>")]


def _inline(text: str) -> str:
    text = html.escape(text, quote=False)
    for pattern, repl in _INLINE:
        text = pattern.sub(repl, text)
    return text


_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:.8em 0;font-size:.9em}
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}th{background:#f3f3f3}
img{max-width:100%;border:1px solid #eee}figure{margin:1em 0}figcaption,.caption{font-style:
italic;color:#555;font-size:.9em}pre{background:#f7f7f7;padding:.8em;overflow:auto;
font-size:.85em}.note{border-left:4px solid #e0a800;background:#fff8e1;padding:.5em 1em}"""


def to_html(blocks: list[Block], title: str) -> str:
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>"]
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Table):
            rows = ["<tr>" + "".join(f"<th>{_inline(h)}</th>" for h in b.header) + "</tr>"]
            rows += ["<tr>" + "".join(f"<td>{_inline(str(c))}</td>" for c in r) + "</tr>"
                     for r in b.rows]
            out.append("<table>" + "".join(rows) + "</table>")
            if b.caption:
                out.append(f'<p class="caption">{_inline(b.caption)}</p>')
        elif isinstance(b, Figure):
            out.append(f'<figure><img src="{html.escape(b.path)}" alt="{html.escape(b.caption)}">'
                       f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
        elif isinstance(b, Code):
            out.append(f"<pre><code>{html.escape(b.text.rstrip())}</code></pre>")
        elif isinstance(b, Notes):
            items = "".join(f"<li>{_inline(i)}</li>" for i in b.items)
            out.append(f'<div class="note"><strong>{html.escape(b.title)}</strong>'
                       f"<ul>{items}</ul></div>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
