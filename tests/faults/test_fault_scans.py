"""The lazy scans read a log however a standard tool wrote it.

A log rewritten message by message by mcap's own Writer (what ``mcap recover`` or ``mcap
filter`` leave: valid CRCs, the same metadata) once gave 0 rows from ``scan_run`` and
``scan_trials`` without a word, while ``read_log`` read all of it.  Here each layout the Writer
can make (chunks of its default size, tiny chunks, no chunks at all, the metadata after the
messages, no message indexes, no summary indexes, a file cut short) is scanned, and every row
must equal ``read_log``'s.  A layout that cannot be scanned is one line, never 0 rows.
"""

from __future__ import annotations

import warnings

import numpy as np
import polars as pl
import pytest
from fault_support import rewrite_log
from mcap.writer import IndexType

from grounding.analysis import scan_run, scan_trials
from grounding.logging.errors import IncompleteLogWarning, LogFormatError
from grounding.logging.reader import read_log

LAYOUTS = {
    "default chunks": {},
    "4 KiB chunks": {"chunk_size": 4096},
    "unchunked": {"chunked": False},
    "metadata after the messages": {"metadata_last": True, "chunk_size": 4096},
    "no message indexes": {"chunk_size": 4096,
                           "index_types": IndexType.CHUNK | IndexType.METADATA},
    "no chunk or metadata index": {"chunk_size": 4096, "index_types": IndexType.NONE},
    "no summary offsets, channels or statistics": {
        "chunk_size": 4096, "repeat_channels": False, "repeat_schemas": False,
        "use_summary_offsets": False, "use_statistics": False},
}


@pytest.fixture(scope="module")
def source(logged_run):
    return logged_run / "rep-000.mcap"


@pytest.fixture(scope="module")
def expected(source):
    log = read_log(source)
    return log.steps, log.trials


def _same(frame: pl.DataFrame, rows: np.ndarray, fields: list[str]) -> None:
    assert frame.height == len(rows) > 0
    for name in fields:
        assert np.array_equal(np.stack(frame[name].to_numpy()) if rows[name].ndim > 1
                              else frame[name].to_numpy(), rows[name], equal_nan=True), name


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_a_log_rewritten_by_mcaps_writer_scans_whole(source, expected, tmp_path, layout):
    log = rewrite_log(source, tmp_path / "rep-000.mcap", **LAYOUTS[layout])
    steps, trials = expected
    assert len(read_log(log).steps) == len(steps)
    _same(scan_run(log).collect(), steps, ["step", "stage", "epoch", "word", "hidden",
                                           "imitator_angles", "target"])
    _same(scan_trials(log).collect(), trials, ["first_step", "n_steps", "word",
                                               "final_posture_error"])
    test = scan_run(log).filter(pl.col("stage_name") == "TEST").select("step").collect()
    assert test.height == int((steps["stage"] == 3).sum()) > 0  # the pushdown, too


@pytest.mark.parametrize("layout", ["4 KiB chunks", "unchunked"])
def test_a_rewritten_log_cut_short_scans_to_its_last_whole_record(source, tmp_path, layout):
    log = rewrite_log(source, tmp_path / "full.mcap", **LAYOUTS[layout])
    cut = tmp_path / "rep-000.mcap"
    cut.write_bytes(log.read_bytes()[: log.stat().st_size * 2 // 3])
    with pytest.warns(IncompleteLogWarning):
        read = read_log(cut)
    with pytest.warns(IncompleteLogWarning, match="never finished"):
        scanned = scan_run(cut).select("step").collect()
    assert scanned.height == len(read.steps) > 0
    assert np.array_equal(scanned["step"].to_numpy(), read.steps["step"])


def test_a_layout_that_cannot_be_scanned_is_one_line_not_zero_rows(source, tmp_path):
    """A /step channel of another schema: refused, naming the file, rather than scanned as a
    log without steps."""
    log = rewrite_log(source, tmp_path / "rep-000.mcap", enable_crcs=False,
                      enable_data_crcs=False)  # no CRC that the edit below would break
    log.write_bytes(log.read_bytes().replace(b"grounding_msgs/msg/Step",
                                             b"grounding_msgs/msg/Stap"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(LogFormatError, match=r"rep-000\.mcap: channel /step has schema "
                                                 r"'grounding_msgs/msg/Stap'"):
            scan_run(log).collect()
