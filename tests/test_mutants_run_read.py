"""``Run.read`` (analysis/source.py) reads a replication's log as the run was opened: only the
/step fields asked for, and with the CRCs checked unless the run was opened with
``verify=False``, however the file has changed since it was opened."""

from __future__ import annotations

import pytest
from known_support import Plan, known_act, write_known_log
from mcap.opcode import Opcode

from grounding.analysis.source import open_run
from grounding.logging.errors import LogFormatError
from grounding.logging.records import Records


def test_a_replications_log_is_read_with_the_fields_asked_for(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_known_log(path, Plan(), known_act)
    run = open_run(path)
    some = run.read(run.logs[0], ["output"])
    assert some.steps.dtype.names == ("step", "output") and len(some.steps) == 164
    assert "hidden" in run.read(run.logs[0]).steps.dtype.names


def test_a_replications_log_is_checked_as_the_run_was_opened(tmp_path):
    """One byte changed in a Message Index record, which no decompression reads, after the
    run was opened (open_run checks the file it finds; this is a file changed since): only
    the data section's CRC tells, so a checked read refuses the log, an unchecked one reads
    it."""
    path = tmp_path / "rep-000.mcap"
    write_known_log(path, Plan(), known_act)
    checked, unchecked = open_run(path), open_run(path, verify=False)
    data = bytearray(path.read_bytes())
    body = next(at for op, at, _ in Records(bytes(data)) if op == Opcode.MESSAGE_INDEX)
    data[body + 8] ^= 0xFF  # inside its first (log time, offset) pair
    path.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match="does not match its CRC"):
        checked.read(checked.logs[0])
    assert len(unchecked.read(unchecked.logs[0]).steps) == 164
