"""Reading numbers back out of a report.md, for the tests that recompute them.

A report prints numbers as ``0.072`` or ``0.072 ± 0.020`` (three decimals; two significant
digits below 0.01), percentages, and sentences.  These helpers find a section by its heading,
a table by its header, and a printed number's value and precision, so that a test can say
"this cell is that value, rounded as printed" without copying the report's formatting rules.
"""

from __future__ import annotations

import re

NUMBER = r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|–)"


def section(md: str, heading: str) -> str:
    """The text under the heading whose title is ``heading`` (any level), up to the next
    heading of the same or a higher level."""
    lines = md.splitlines()
    start = next(i for i, line in enumerate(lines)
                 if line.startswith("#") and line.lstrip("#").strip() == heading)
    level = len(lines[start]) - len(lines[start].lstrip("#"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("#")
                and len(lines[i]) - len(lines[i].lstrip("#")) <= level), len(lines))
    return "\n".join(lines[start + 1:end])


def tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table in ``text``: rows of cells, the header first (the separator
    dropped)."""
    out, current = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]
            if not all(set(c) <= {"-"} for c in cells):
                current.append(cells)
        elif current:
            out.append(current)
            current = []
    return out


def table(text: str, first_header: str) -> dict[str, dict[str, str]]:
    """The table whose first header cell is ``first_header``: row name -> column -> cell."""
    for t in tables(text):
        if t[0][0] == first_header:
            return {row[0]: dict(zip(t[0][1:], row[1:], strict=True)) for row in t[1:]}
    raise AssertionError(f"no table headed {first_header!r}")


def paragraphs(text: str) -> list[str]:
    return [p.strip() for p in text.split("\n\n")
            if p.strip() and not p.startswith(("|", "!", "*", "#"))]


def paragraph(text: str, start: str) -> str:
    """The paragraph of ``text`` that begins with ``start``."""
    found = [p for p in paragraphs(text) if p.startswith(start)]
    assert len(found) == 1, f"{len(found)} paragraphs begin with {start!r}"
    return found[0]


def printed(cell: str) -> tuple[float, float]:
    """A printed number (``0.072``, ``-0.0042``, ``1.2e+03``, ``75 %``) and half a unit of its
    last printed digit: the error its rounding allows."""
    text = cell.strip().rstrip("%").strip()
    value = float(text)
    mantissa = text.split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.split("e")[1]) if "e" in text else 0
    return value, 0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-9)


def shows(cell: str, value: float) -> bool:
    """Whether ``cell`` is ``value`` rounded to the digits it prints."""
    got, slack = printed(cell)
    return abs(got - value) <= slack + 1e-12


def mean_sd(cell: str) -> tuple[str, str | None]:
    """``0.072 ± 0.020`` -> ("0.072", "0.020"); a cell without a spread -> (it, None)."""
    parts = [p.strip() for p in cell.split("±")]
    return parts[0], parts[1] if len(parts) > 1 else None


def shows_mean_sd(cell: str, mean: float, sd: float | None) -> bool:
    m, s = mean_sd(cell)
    if sd is None or s is None:
        return s is None and sd is None and shows(m, mean)
    return shows(m, mean) and shows(s, sd)
