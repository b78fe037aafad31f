"""The report written in two processes (analysis/parallel.py) is the report one process
writes, byte for byte; and what goes wrong in the second process is raised in the first, as
it was raised there."""

import filecmp
import os
import shutil

import pytest

from grounding.analysis import parallel
from grounding.analysis.errors import AnalysisError


def test_two_processes_write_the_report_one_process_writes(smoke_report, logged_smoke,
                                                           tmp_path):
    """Against conftest's one-process report of the same run (a copy elsewhere): every file
    the same, byte for byte, but report.md and report.html, which differ only in the run's
    path and the line that says how long the report took; and the progress counts every part
    once, in order."""
    from grounding.analysis.report import report_parts, write_report
    from grounding.analysis.source import open_run

    run = shutil.copytree(logged_smoke, tmp_path / "run")
    seen = []
    two = write_report(run, workers=2, progress=lambda d, t, w: seen.append((d, t, w)))
    one = smoke_report.folder
    names = sorted(p.name for p in one.iterdir())
    assert sorted(p.name for p in two.iterdir()) == names and "pca.png" in names
    differ = [n for n in names if not filecmp.cmp(one / n, two / n, shallow=False)]
    assert differ == ["report.html", "report.md"]
    for name in differ:
        a = (one / name).read_text().replace(str(one.parent), "RUN").splitlines()
        b = (two / name).read_text().replace(str(run), "RUN").splitlines()
        changed = [x for x, y in zip(a, b, strict=True) if x != y]
        assert len(changed) == 1 and "This report was written by" in changed[0]
    total = report_parts(open_run(run))
    assert [d for d, _, _ in seen] == list(range(total + 1))
    assert {t for _, t, _ in seen} == {total}
    assert {w for _, _, w in seen} >= {"the training curves", "pca", "categorical perception"}


def _refuses(ctx):
    raise AnalysisError("this part cannot be written")


def _dies(ctx):
    os._exit(3)


def test_an_error_in_the_second_process_is_raised_in_the_first(tmp_path):
    second = parallel.SecondProcess()
    try:
        second.start([_refuses], None, tmp_path)
        with pytest.raises(AnalysisError, match="this part cannot be written") as e:
            second.results()
        assert "raised in the report's second process" in "\n".join(e.value.__notes__)
    finally:
        second.close()


def test_a_second_process_that_dies_is_an_error_not_a_wait(tmp_path):
    second = parallel.SecondProcess()
    try:
        second.start([_dies], None, tmp_path)
        with pytest.raises(RuntimeError, match=r"died \(exit status 3\)"):
            second.results()
    finally:
        second.close()


def test_a_second_process_never_handed_work_stops_with_the_report():
    """A report stopped before its logs were read (an error, a Ctrl-C) leaves nothing behind."""
    second = parallel.SecondProcess()
    second.close()
    assert second._process.poll() is not None


def test_the_second_process_is_out_of_reach_of_the_terminals_ctrl_c():
    """It runs in a session of its own: a Ctrl-C or a SIGTERM to the command's process group
    reaches the report, which stops it."""
    second = parallel.SecondProcess()
    try:
        assert os.getsid(second._process.pid) != os.getsid(0)
        assert os.getpgid(second._process.pid) != os.getpgid(0)
    finally:
        second.close()
