"""The report as a list of blocks, rendered twice: Markdown and HTML with the same content.

Writing the report once as data (headings, paragraphs, tables, figures, code, notes, lists,
word badges, a contents list, side-by-side columns and folded parts) and rendering it two ways
is what keeps ``report.md`` and ``report.html`` from drifting apart.  Paragraph text may use
three bits of Markdown, ``code``, **bold** and *italics*; the HTML renderer translates exactly
those after escaping everything else.  Headings get GitHub's anchors (``anchor``), so the
contents list links the same places in both.  The HTML stands alone: no script, no font or
style from the network, so a report opens offline.
"""

from __future__ import annotations

import html
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path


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


@dataclass
class Bullets:
    items: list[str]
    title: str = ""


@dataclass
class Badge:
    label: str
    detail: str
    ok: bool | None  # None: no verdict (not tested)


@dataclass
class Badges:
    """A row of small labelled verdicts (a word, learned or not): chips in HTML, one line each
    in Markdown."""

    items: list[Badge]


@dataclass
class Contents:
    """The list of the level-2 headings that follow it (and their level-3 ones)."""


@dataclass
class Columns:
    """Blocks side by side in HTML (one after the other in Markdown)."""

    columns: list[list]
    shares: tuple[int, ...] = ()


@dataclass
class Details:
    """Folded blocks: ``<details>`` in both renderings (GitHub renders the Markdown's too)."""

    summary: str
    blocks: list


Block = Heading | Para | Table | Figure | Code | Notes | Bullets | Badges | Contents | Columns \
    | Details


def anchor(text: str) -> str:
    """GitHub's anchor of a heading: lower case, Markdown marks and punctuation dropped,
    spaces to hyphens."""
    text = re.sub(r"[`*]", "", text).strip().lower()
    return re.sub(r"\s", "-", re.sub(r"[^\w\- ]", "", text))


def _headings(blocks: list) -> list[Heading]:
    out = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(b)
        elif isinstance(b, Columns):
            out += [h for col in b.columns for h in _headings(col)]
    return out


def _contents(blocks: list, at: int) -> list[tuple[int, str]]:
    return [(h.level, h.text) for h in _headings(blocks[at + 1:]) if h.level in (2, 3)]


def _badge_md(b: Badge) -> str:
    mark = {True: "✓", False: "✗", None: "·"}[b.ok]
    return f"{mark} **{b.label}** {b.detail}".rstrip()


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: list[Block]) -> str:
    return "\n\n".join(_markdown(blocks, blocks)) + "\n"


def _markdown(blocks: list, whole: list) -> list[str]:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Contents):
            items = _contents(whole, whole.index(b))
            out.append("\n".join(f"{'  ' * (level - 2)}- [{re.sub(r'[`*]', '', text)}]"
                                 f"(#{anchor(text)})" for level, text in items))
        elif isinstance(b, Columns):
            out += [part for col in b.columns for part in _markdown(col, whole)]
        elif isinstance(b, Details):
            inner = "\n\n".join(_markdown(b.blocks, whole))
            out.append(f"<details><summary>{html.escape(b.summary)}</summary>\n\n{inner}\n\n"
                       "</details>")
        elif isinstance(b, Bullets):
            lines = ([b.title] if b.title else []) + [f"- {i}" for i in b.items]
            out.append("\n".join(lines))
        elif isinstance(b, Badges):
            out.append("\n".join(f"- {_badge_md(i)}" for i in b.items))
        elif isinstance(b, Heading):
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
    return out


_INLINE = [(re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
           (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
           (re.compile(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])"), r"<em>\1</em>")]


def _inline(text: str) -> str:
    text = html.escape(text, quote=False)
    for pattern, repl in _INLINE:
        text = pattern.sub(repl, text)
    return text


_STYLE = """body{font-family:system-ui,sans-serif;max-width:1240px;margin:1.2em auto;
padding:0 1em;line-height:1.45;color:#222;font-size:15px}h1{font-size:1.5em;margin:.2em 0 .4em}
h2{font-size:1.25em;margin:1.4em 0 .5em;border-bottom:1px solid #ddd}h3{font-size:1.05em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}td,th{border:1px solid #ccc;
padding:.2em .55em;text-align:left}th{background:#f3f3f3}img{max-width:100%;height:auto}
figure{margin:.8em 0}figcaption,.caption{font-style:italic;color:#555;font-size:.88em}
pre{background:#f7f7f7;padding:.8em;overflow:auto;font-size:.85em}.note{border-left:4px solid
#e0a800;background:#fff8e1;padding:.4em 1em;margin:.6em 0}.columns{display:flex;gap:1.5em;
align-items:flex-start;flex-wrap:wrap}.columns>div{min-width:320px}.badges{display:flex;
flex-wrap:wrap;gap:.3em;margin:.5em 0}.badge{border-radius:4px;padding:.15em .5em;
font-size:.85em;border:1px solid}.badge.yes{background:#e6f4ea;border-color:#81c995}
.badge.no{background:#fce8e6;border-color:#f28b82}.badge.none{background:#f1f3f4;
border-color:#ccc}.badge small{color:#555}details{margin:.5em 0}summary{cursor:pointer;
font-weight:600}nav ul{columns:2;margin:.3em 0}"""


def png_size(path: Path) -> tuple[int, int] | None:
    """A PNG's width and height from its header, or None for a file that is not one (yet)."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError:
        return None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    return struct.unpack(">II", head[16:24])


def to_html(blocks: list[Block], title: str, folder: Path | None = None) -> str:
    """The page; ``folder`` (the report's) lets each figure be shown at its own size, so
    that at 100 % a figure's text is the size it was drawn at."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>"]
    out += _html(blocks, blocks, folder)
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _html(blocks: list, whole: list, folder: Path | None) -> list[str]:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f'<h{b.level} id="{anchor(b.text)}">{_inline(b.text)}</h{b.level}>')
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
            size = png_size(folder / b.path) if folder is not None else None
            dims = f' width="{size[0]}" height="{size[1]}"' if size else ""
            src = html.escape(b.path)
            out.append(f'<figure><a href="{src}"><img src="{src}"{dims} '
                       f'alt="{html.escape(b.caption)}"></a>'
                       f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
        elif isinstance(b, Code):
            out.append(f"<pre><code>{html.escape(b.text.rstrip())}</code></pre>")
        elif isinstance(b, Notes):
            items = "".join(f"<li>{_inline(i)}</li>" for i in b.items)
            out.append(f'<div class="note"><strong>{html.escape(b.title)}</strong>'
                       f"<ul>{items}</ul></div>")
        elif isinstance(b, Bullets):
            items = "".join(f"<li>{_inline(i)}</li>" for i in b.items)
            out.append((f"<p>{_inline(b.title)}</p>" if b.title else "") + f"<ul>{items}</ul>")
        elif isinstance(b, Badges):
            kind = {True: "yes", False: "no", None: "none"}
            chips = "".join(f'<span class="badge {kind[i.ok]}">{_inline(i.label)} '
                            f"<small>{_inline(i.detail)}</small></span>" for i in b.items)
            out.append(f'<div class="badges">{chips}</div>')
        elif isinstance(b, Contents):
            groups: list[tuple[str, list[str]]] = []
            for level, text in _contents(whole, whole.index(b)):
                link = f'<a href="#{anchor(text)}">{_inline(text)}</a>'
                if level == 2 or not groups:
                    groups.append((link, []))
                else:
                    groups[-1][1].append(link)
            lis = "".join(f"<li>{top}" + (f"<ul>{''.join(f'<li>{s}</li>' for s in subs)}</ul>"
                                          if subs else "") + "</li>" for top, subs in groups)
            out.append(f"<nav><ul>{lis}</ul></nav>")
        elif isinstance(b, Columns):
            shares = b.shares or (1,) * len(b.columns)
            cols = "".join(f'<div style="flex:{share}">{"".join(_html(col, whole, folder))}</div>'
                           for share, col in zip(shares, b.columns, strict=True))
            out.append(f'<div class="columns">{cols}</div>')
        elif isinstance(b, Details):
            inner = "\n".join(_html(b.blocks, whole, folder))
            out.append(f"<details><summary>{html.escape(b.summary)}</summary>\n{inner}\n"
                       "</details>")
    return out
