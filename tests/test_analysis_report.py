"""The report of a real (smoke) run: every section and figure, the same content in Markdown and
HTML, the table equal to summary.json (conftest's ``smoke_report``, the suite's one report with
its figures drawn); and reports of killed runs, with notes (their figures built, not drawn:
``undrawn_figures``, tests/report_support.py)."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import polars as pl
import pytest
from polars.testing import assert_frame_equal

from grounding.analysis.report import write_report
from grounding.analysis.synthetic import FakeRun, write_fake_run

FIGURES = ["fig4", "curves_levels", "curves_words", "hidden_at_test", "signature",
           "categorical", "pca", "modules"]


def _grounding_run(out, *extra):
    cmd = [sys.executable, "-m", "grounding.cli.main", "run", "--preset", "smoke", "--out",
           str(out), "--no-report", "--no-replay", "--quiet", *extra]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return out


def _headings(md: str, html: str):
    from_md = [re.sub(r"[`*]", "", line.lstrip("#").strip()) for line in md.splitlines()
               if line.startswith("#")]
    from_html = [re.sub(r"<[^>]+>", "", h) for h in re.findall(r"<h\d[^>]*>(.*?)</h\d>", html)]
    return from_md, [h.replace("&amp;", "&") for h in from_html]


def test_report_has_every_section_figure_and_table(smoke_report):
    out = smoke_report.folder
    assert out.name == "report"
    for name in FIGURES:
        assert (out / f"{name}.png").stat().st_size > 10_000, name
    md, html = (out / "report.md").read_text(), (out / "report.html").read_text()
    for name in FIGURES:
        assert f"({name}.png)" in md and f'src="{name}.png"' in html
    md_heads, html_heads = _headings(md, html)
    assert md_heads == html_heads
    assert "Against the paper: errors after training (Fig. 4)" in md_heads
    separators = [line for line in md.splitlines() if line.startswith("|---")]
    assert len(separators) >= 7 and html.count("<table>") == len(separators)
    for table in out.glob("*.parquet"):
        assert pl.read_parquet(table).height > 0, table.name
    assert "not reported" in md  # the paper gives no numbers for the average panel
    assert "resolved configuration" in md and "steps_per_action = 20" in md


def test_report_table_matches_summary_json(logged_smoke, smoke_report):
    summary = json.loads((logged_smoke / "summary.json").read_text())
    table = pl.read_parquet(smoke_report.folder / "fig4_levels.parquet")
    assert table["level_name"].to_list() == list(summary["levels"])
    for row in table.iter_rows(named=True):
        s = summary["levels"][row["level_name"]]
        for key in ("final", "average"):
            assert row[f"{key}_mean"] == pytest.approx(s[f"{key}_rms"]["mean"], abs=1e-6)
            assert row[f"{key}_sd"] == pytest.approx(s[f"{key}_rms"]["sd"], abs=1e-6)
    words = pl.read_parquet(smoke_report.folder / "test_words.parquet")
    for row in words.iter_rows(named=True):
        s = summary["words"][row["word_name"]]
        assert row["final_mean"] == pytest.approx(s["final_rms"], abs=1e-6)
        assert row["success_mean"] == pytest.approx(s["success_rate"])
    md = (smoke_report.folder / "report.md").read_text()
    assert "agree with the runner's `summary.json`" in md
    assert "agree to within" in md  # the /trial check


def test_sentences_are_computed_from_the_data(logged_smoke, smoke_report):
    md = (smoke_report.folder / "report.md").read_text()
    summary = json.loads((logged_smoke / "summary.json").read_text())
    bg = summary["levels"]["BG"]["final_rms"]["mean"]
    assert f"BG {bg:.3f}" in md  # the Fig. 4 sentence quotes this run's numbers


def test_report_of_a_killed_real_run(logged_smoke, tmp_path, undrawn_figures):
    """rep-001 cut as a SIGKILLed writer leaves it; the manifest says interrupted."""
    run = shutil.copytree(logged_smoke, tmp_path / "killed")
    log = run / "rep-001.mcap"
    data = log.read_bytes()
    log.write_bytes(data[: len(data) * 6 // 10])
    manifest = json.loads((run / "manifest.json").read_text())
    (run / "manifest.json").write_text(json.dumps(manifest | {"status": "interrupted"}))
    out = write_report(run, tmp_path / "out", workers=1)
    md = (out / "report.md").read_text()
    assert "This run is incomplete or unusual" in md
    assert "rep-001.mcap was never finished" in md and "'interrupted'" in md
    assert "unmatched" in md or "agree to within" in md
    assert (out / "curves_levels.png").exists() and (out / "fig4.png").exists()


def test_report_of_a_log_that_never_reached_the_test(tmp_path, undrawn_figures):
    fake = FakeRun(steps_per_action=100, replications=1)  # ~6 chunks: half of them survive
    run = write_fake_run(tmp_path / "run", fake, kill_at=0.5)
    out = write_report(run / "rep-000.mcap", workers=1)
    assert out == run / "rep-000-report"
    md = (out / "report.md").read_text()
    assert "never finished" in md
    assert "No replication reached the test stage" in md
    assert "Not available: no replication with logged steps reached the test stage." in md
    assert (out / "curves_levels.png").exists() and (out / "categorical.png").exists()
    assert not (out / "fig4.png").exists()


@pytest.mark.slow
def test_report_of_a_trials_only_log(tmp_path):
    run = _grounding_run(tmp_path / "trials", "--log", "trials")
    out = write_report(run, workers=1)
    md = (out / "report.md").read_text()
    assert "logged trials only" in md
    assert (out / "fig4.png").exists() and (out / "curves_levels.png").exists()


@pytest.mark.slow
def test_parallel_and_serial_reports_agree(logged_smoke, smoke_report, tmp_path):
    out = write_report(logged_smoke, tmp_path / "parallel", workers=2)
    for name in ("fig4_levels", "curves_levels", "signature_words", "categorical_epochs"):
        assert_frame_equal(pl.read_parquet(out / f"{name}.parquet"),
                           pl.read_parquet(smoke_report.folder / f"{name}.parquet"),
                           rel_tol=1e-9)


@pytest.mark.slow
def test_ten_paper_sized_replications_fit_in_memory(tmp_path):
    """Ten ~750k-step logs: the report is written with at most 4 GB in all processes."""
    bench = subprocess.run([sys.executable, "bench/bench_analysis.py"], capture_output=True,
                           text=True, timeout=900, cwd=Path(__file__).resolve().parents[1])
    assert bench.returncode == 0, bench.stderr
    ten = bench.stdout.strip().splitlines()[-1]
    assert ten.startswith("10 replications (7.5")
    total = float(re.search(r"<= (\d+) MB in all", ten).group(1))
    assert total < 4000, ten
