"""`grounding analyze`: a report for a run; one clear line and exit 2 for bad input."""

import json

import pytest
from fake_runs import FakeRun, write_fake_replication, write_fake_run

SMALL = FakeRun(bg_epochs=1, hg1_epochs=1, hg2_epochs=1, steps_per_action=8, replications=1)


def _one_line_error(done, *needles):
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("grounding analyze: error: "), done.stderr
    for needle in needles:
        assert needle in lines[0]


def test_analyze_writes_the_report(cli, tmp_path):
    run = write_fake_run(tmp_path / "run", SMALL)
    # the report's figures built but not drawn (tests/report_support.py): not looked at here
    done = cli("analyze", str(run), "--out", str(tmp_path / "rep"), "--jobs", "1", figures=False)
    assert done.returncode == 0, done.stderr
    assert str(tmp_path / "rep" / "report.html") in done.stdout
    assert (tmp_path / "rep" / "report.md").exists()


def test_a_folder_that_is_not_a_run(cli, tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    _one_line_error(cli("analyze", str(tmp_path)), "is not a run folder")


def test_a_manifest_of_something_else(cli, tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "other", "logs": []}))
    _one_line_error(cli("analyze", str(tmp_path)), "not a grounding run manifest")


def test_a_file_that_is_not_mcap(cli, tmp_path):
    path = tmp_path / "rep-000.mcap"
    path.write_text("this is not a log\n" * 20)
    _one_line_error(cli("analyze", str(path)), "not an MCAP file")


def test_a_missing_path(cli, tmp_path):
    _one_line_error(cli("analyze", str(tmp_path / "nowhere")), "no such file or folder")


def test_a_log_of_another_schema_version(cli, tmp_path, monkeypatch):
    from grounding.logging import writer

    original = writer.schema_metadata
    monkeypatch.setattr(writer, "schema_metadata", lambda *args: original(*args) | {
        "version": "99"})
    write_fake_replication(tmp_path / "rep-000.mcap", SMALL, 0)
    monkeypatch.undo()
    _one_line_error(cli("analyze", str(tmp_path / "rep-000.mcap")), "schema version 99",
                    "reads version 1")


def test_a_damaged_log(cli, tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_fake_replication(path, SMALL, 0)
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = b"\xff" * 64
    path.write_bytes(bytes(data))
    done = cli("analyze", str(path), "--jobs", "1")
    _one_line_error(done)


@pytest.mark.parametrize("args", [["--jobs", "0"]])
def test_bad_options(cli, tmp_path, args):
    run = write_fake_run(tmp_path / "run", SMALL)
    _one_line_error(cli("analyze", str(run), *args), "--jobs")
