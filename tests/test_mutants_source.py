"""What the analysis says of a log that was never finished (analysis/source.py
``unfinished_note``, through frames.load and collect): its name, and the steps and trials read
from its complete chunks; and the replications' tables put together (collect.Collected.cat)."""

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


def test_a_cut_logs_note_reaches_the_collected_replication(tmp_path):
    from grounding.analysis.collect import collect

    path = tmp_path / "rep-000.mcap"
    write_known_log(path, Plan(), known_act, chunk_size=2000)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    (partial,) = collect(open_run(path), workers=1).partials
    assert partial.notes[0].startswith("rep-000.mcap was never finished (a killed run?): ")


def test_the_replications_tables_concatenate_across_types_and_from_none(tmp_path):
    """A replication whose column is all null (Null) beside one of floats; none at all."""
    from types import SimpleNamespace

    import polars as pl

    from grounding.analysis.collect import Collected

    write_known_log(tmp_path / "rep-000.mcap", Plan(), known_act)
    run = open_run(tmp_path / "rep-000.mcap")
    parts = [SimpleNamespace(t=pl.DataFrame({"v": [None]})),
             SimpleNamespace(t=pl.DataFrame({"v": [0.5]})), SimpleNamespace(t=pl.DataFrame())]
    assert Collected(run, parts, 0.0).cat("t")["v"].to_list() == [None, 0.5]
    assert Collected(run, [], 0.0).cat("t").shape == (0, 0)
