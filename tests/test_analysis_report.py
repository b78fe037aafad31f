"""The report of a real (smoke) run: every section and figure, the same content in Markdown and
HTML, the table equal to summary.json, report.md's levels, words and counts against
summary.json, rep-NNN.json and the logs (conftest's ``smoke_report``, the suite's one report
with its figures drawn); and reports of killed runs, with notes (their figures built, not
drawn: ``undrawn_figures``, tests/report_support.py).  A constructed run's report, number by
number, is tests/test_known_report.py's."""

import json
import re
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

import polars as pl
import pytest
from fake_runs import FakeRun, write_fake_run
from polars.testing import assert_frame_equal
from report_reading import paragraph, section, shows_mean_sd, table

from grounding.analysis.report import write_report
from grounding.logging.reader import read_log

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
    for parquet in out.glob("*.parquet"):
        assert pl.read_parquet(parquet).height > 0, parquet.name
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


# ------------------------------------------------------------------ its numbers, by other routes
def test_a_real_runs_report_prints_the_summarys_level_means_and_sds(logged_smoke, smoke_report):
    md = (smoke_report.folder / "report.md").read_text()
    summary = json.loads((logged_smoke / "summary.json").read_text())
    rows = table(section(md, "Against the paper: errors after training (Fig. 4)"), "level")
    assert list(rows) == list(summary["levels"])
    for level, row in rows.items():
        s = summary["levels"][level]
        assert shows_mean_sd(row["final RMS (rad), ours"], s["final_rms"]["mean"],
                             s["final_rms"]["sd"])
        assert shows_mean_sd(row["average RMS (rad), ours"], s["average_rms"]["mean"],
                             s["average_rms"]["sd"])
        assert row["replications"] == str(summary["replications_completed"])


def test_a_real_runs_report_prints_each_words_errors_and_success_from_the_results(
        logged_smoke, smoke_report):
    """The per-word table against the replications' own rep-NNN.json: the mean and sd of
    each word's final and average errors, the share of replications whose every joint was
    within the tolerance (the runner's ``success``, from its joint errors)."""
    md = (smoke_report.folder / "report.md").read_text()
    results = [json.loads(p.read_text()) for p in sorted(logged_smoke.glob("rep-*.json"))]
    tol = 0.1
    rows = table(section(md, "Each word at test"), "word")
    assert set(rows) == set(results[0]["words"])
    for word, row in rows.items():
        ws = [r["words"][word] for r in results]
        assert all(w["success"] == all(abs(e) <= tol for e in w["final_joint_errors"])
                   for w in ws)
        assert row["success"] == f"{100 * statistics.fmean(w['success'] for w in ws):.0f} %"
        for key, column in (("final_rms", "final RMS (rad)"),
                            ("average_rms", "average RMS (rad)")):
            values = [w[key] for w in ws]
            assert shows_mean_sd(row[column], statistics.fmean(values),
                                 statistics.stdev(values)), word


def test_a_real_runs_report_counts_its_logs_steps_and_trials(logged_smoke, smoke_report):
    md = (smoke_report.folder / "report.md").read_text()
    logs = [read_log(p) for p in sorted(logged_smoke.glob("rep-*.mcap"))]
    steps = sum(len(log.steps) for log in logs)
    assert f"2 replications analysed, 2 reached the test; {steps:,} logged steps" in md
    text = paragraph(section(md, "Posture error over training"), "All values")
    trials = sum(len(log.trials) for log in logs)
    assert f"Of {trials} scored trials, {trials} have a /trial row from the runner" in text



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
