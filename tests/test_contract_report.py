"""The paper's numbers, wherever the project quotes them, are the paper's and in the right rows.

Section 3 of Cangelosi & Riga (2006) gives the final RMS posture errors at test in its text:
"a final average posture error of 0.08" for the basic (BG) words, "a final posture error of
0.05" for the first-order (HG1) and "a final posture *RMS* error of 0.09" for the second-order
(HG2) words, "averaged over the 10 replications"; for the average errors only Fig. 4's bars.
These are the numbers a reader compares a run with, so a swap (HG1 and HG2 are close, and the
order BG, HG1, HG2 is not the order of the values) would mislead silently: the owner
(core/names.py) is checked against the quote, and then every place that renders them, on the
report of a real run (conftest's ``smoke_report``, the two-replication smoke run's, drawn as the
product draws it): the Fig. 4 table's data (fig4_levels.parquet), report.md, report.html, the
sentence comparing ours with the paper's, the figure's paper bars; then the run's printed
table, and a sweep's report.
"""

from __future__ import annotations

import json
import re
from html import unescape

import polars as pl

from grounding.analysis.sweep_table import sweep_report
from grounding.core.names import PAPER_FINAL_RMS
from grounding.experiment.outcome_text import levels_table

# section 3, as quoted in the module docstring (the test's own copy, not the product's)
PAPER = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}
HEADING = "Against the paper: errors after training (Fig. 4)"


def test_the_papers_values_are_section_3s():
    assert PAPER_FINAL_RMS == PAPER


def test_the_fig4_table_data_holds_each_levels_paper_value(smoke_report):
    out, _ = smoke_report
    table = pl.read_parquet(out / "fig4_levels.parquet")
    assert table["level_name"].to_list() == ["BG", "HG1", "HG2"]
    assert table["level"].to_list() == [0, 1, 2]
    for row in table.iter_rows(named=True):
        assert row["paper_final"] == PAPER[row["level_name"]], row["level_name"]


def _md_table_after(md: str, heading: str) -> tuple[list[str], list[list[str]]]:
    """The first table after ``heading``: its header cells and its rows' cells."""
    lines = md[md.index(heading):].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows[0], [r for r in rows[2:]]


def test_report_md_puts_each_paper_value_in_its_levels_row(smoke_report):
    out, _ = smoke_report
    md = (out / "report.md").read_text()
    header, rows = _md_table_after(md, "## " + HEADING)
    column = header.index("final, paper")
    got = {r[0]: r[column] for r in rows}
    assert got == {level: f"{value:.2f}" for level, value in PAPER.items()}
    assert header[header.index("average, paper")] and all(
        r[header.index("average, paper")] == "not reported" for r in rows)


def test_report_html_puts_each_paper_value_in_its_levels_row(smoke_report):
    out, _ = smoke_report
    html = (out / "report.html").read_text()
    section = html[html.index(HEADING):]
    table = re.search(r"<table>(.*?)</table>", section, re.S).group(1)
    rows = [[unescape(re.sub(r"<[^>]+>", "", c)) for c in re.findall(r"<t[hd]>(.*?)</t[hd]>", r)]
            for r in re.findall(r"<tr>(.*?)</tr>", table)]
    column = rows[0].index("final, paper")
    assert {r[0]: r[column] for r in rows[1:]} == {k: f"{v:.2f}" for k, v in PAPER.items()}


def test_the_comparison_sentence_subtracts_each_levels_own_paper_value(smoke_report):
    """"ours minus the paper's: BG ..., HG1 ... and HG2 ..." and the paper's order of the
    levels, HG1 < BG < HG2, computed from the table's own means and the quoted values."""
    out, _ = smoke_report
    md = (out / "report.md").read_text()
    table = pl.read_parquet(out / "fig4_levels.parquet")
    ours = dict(zip(table["level_name"], table["final_mean"], strict=True))
    diffs = [f"{level} {ours[level] - PAPER[level]:+.3f}" for level in PAPER]
    assert f"ours minus the paper's: {diffs[0]}, {diffs[1]} and {diffs[2]}" in md
    assert "the paper (HG1 < BG < HG2)" in md


def test_the_figures_paper_bars_stand_at_their_levels(smoke_report):
    _, figures = smoke_report
    fig = figures["fig4.png"]
    final = next(ax for ax in fig.axes if ax.get_title().startswith("Final"))
    bars = next(c for c in final.containers if c.get_label() == "paper (section 3)")
    ticks = [t.get_text() for t in final.get_xticklabels()]
    assert ticks == ["BG", "HG1", "HG2"]
    centres = [b.get_x() + b.get_width() / 2 for b in bars]
    assert [round(c) for c in centres] == [0, 1, 2]  # beside ours, at its level's tick
    assert [b.get_height() for b in bars] == [PAPER[t] for t in ticks]


def test_the_runs_printed_table_quotes_each_levels_paper_value(logged_run):
    summary = json.loads((logged_run / "summary.json").read_text())
    lines = levels_table(summary).splitlines()
    assert lines[0].split()[-2:] == ["paper", "final"]
    rows = {line.split()[0]: line.split()[-1] for line in lines[1:4]}
    assert rows == {level: f"{value:.2f}" for level, value in PAPER.items()}


def test_a_sweeps_report_quotes_each_levels_paper_value():
    table = pl.DataFrame({"combination": ["seed=1"], "seed": [0], "status": ["complete"],
                          **{f"{m}_{lv}": [0.1] for lv in PAPER
                             for m in ("final_rms", "average_rms")},
                          **{f"success_rate_{lv}": [1.0] for lv in PAPER},
                          "success_rate": [1.0]})
    text = sweep_report(table, {"grid": {}, "seeds": 1})
    assert "the paper's final errors: BG 0.08, HG1 0.05, HG2 0.09." in text
