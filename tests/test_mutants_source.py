"""What the analysis says of a log that was never finished (analysis/source.py
``unfinished_note``, through frames.load): its name, and the steps and trials read from its
complete chunks."""

from __future__ import annotations

from known_support import Plan, known_act, write_known_log

from grounding.analysis import frames
from grounding.analysis.source import open_run


def test_a_cut_log_is_said_to_be_unfinished_with_what_was_read(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_known_log(path, Plan(), known_act, chunk_size=2000)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    run = open_run(path)
    one = frames.load(run, run.logs[0])
    assert not one.complete
    assert 0 < one.steps.height < 164 and one.trials.height < 29
    assert one.note == (f"rep-000.mcap was never finished (a killed run?): {one.steps.height} "
                        f"steps and {one.trials.height} trials were read from its complete "
                        "chunks.")


def test_a_whole_log_has_no_note(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_known_log(path, Plan(), known_act)
    run = open_run(path)
    one = frames.load(run, run.logs[0])
    assert one.complete and one.note is None and one.steps.height == 164
