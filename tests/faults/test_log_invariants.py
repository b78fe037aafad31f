"""The log's invariants, checked with the mcap library's own reader wherever it can check
them: the CRCs (chunks, data section, summary), every Message Index offset landing on a
Message record of that log time, the summary's counts, and two facts of the step contract
(consecutive trials tile the steps; error = target - output wherever the target is a number).

A real smoke run's log is checked, and a log rewritten with a tiny chunk size from its own
steps, so that a chunk holds many blocks of /step and /trial records.
"""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer, Message, MessageIndex
from mcap.stream_reader import StreamReader

from grounding.logging.log_names import STEP_TOPIC, TRIAL_TOPIC
from grounding.logging.reader import read_log
from grounding.logging.writer import McapLogWriter


@pytest.fixture(scope="module")
def smoke_log(logged_run) -> Path:
    return logged_run / "rep-000.mcap"


@pytest.fixture(scope="module")
def small_chunks(smoke_log, tmp_path_factory) -> Path:
    """The smoke log's steps and trials again, one block per trial, in 4 KiB chunks."""
    log = read_log(smoke_log)
    path = tmp_path_factory.mktemp("small") / "small.mcap"
    metadata = {k: v for k, v in log.metadata.items() if k != "schema"}
    with McapLogWriter(path, urdf=log.urdf, words=log.words, metadata=metadata,
                       chunk_size=1 << 12) as w:
        for trial, t in zip(log.trials, log.trial_log_time_ns, strict=True):
            rows = slice(int(trial["first_step"]), int(trial["first_step"] + trial["n_steps"]))
            w.write_steps(log.steps[rows], log.step_log_time_ns[rows].astype(np.int64))
            w.write_trial(trial, int(t))
    return path


@pytest.fixture(params=["smoke", "small chunks"])
def log_path(request, smoke_log, small_chunks) -> Path:
    return smoke_log if request.param == "smoke" else small_chunks


def _records(path: Path) -> list:
    with open(path, "rb") as f:
        return list(StreamReader(f, emit_chunks=True, validate_crcs=True).records)


def test_mcaps_reader_validates_the_chunk_and_data_section_crcs(log_path):
    with open(log_path, "rb") as f:  # raises CRCValidationError on any mismatch
        records = list(StreamReader(f, validate_crcs=True).records)
    data_end = [r for r in records if isinstance(r, DataEnd)]
    assert len(data_end) == 1 and data_end[0].data_section_crc != 0
    chunks = [r for r in _records(log_path) if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc != 0 for c in chunks)


def test_the_summary_crc_is_right(log_path):
    footer = next(r for r in _records(log_path) if isinstance(r, Footer))
    data = log_path.read_bytes()
    # MCAP: the CRC of the summary section and the footer's fields before the CRC itself
    end = len(data) - 8 - 4
    assert data[end - 8 - 8 - 8 - 1] == Opcode.FOOTER
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start : end])


def test_every_message_index_offset_lands_on_a_message_of_that_time(log_path):
    chunk, checked = None, 0
    for rec in _records(log_path):
        if isinstance(rec, Chunk):
            chunk = zstandard.ZstdDecompressor().decompress(
                rec.data, max_output_size=rec.uncompressed_size)
        elif isinstance(rec, MessageIndex):
            for log_time, offset in rec.records:
                stream = ReadDataStream(io.BytesIO(chunk[offset:]))
                assert stream.read1() == Opcode.MESSAGE, offset
                message = Message.read(stream, stream.read8())
                assert message.log_time == log_time and message.channel_id == rec.channel_id
                checked += 1
    with open(log_path, "rb") as f:
        assert checked == make_reader(f).get_summary().statistics.message_count


def test_the_summary_counts_what_the_file_holds(log_path):
    with open(log_path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        by_topic: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            by_topic[channel.topic] = by_topic.get(channel.topic, 0) + 1
    counts = {summary.channels[c].topic: n
              for c, n in summary.statistics.channel_message_counts.items()}
    assert counts == by_topic
    log = read_log(log_path)
    assert by_topic[STEP_TOPIC] == len(log.steps) and by_topic[TRIAL_TOPIC] == len(log.trials)


def test_consecutive_trials_tile_the_steps(log_path):
    log = read_log(log_path)
    first = log.trials["first_step"].astype(np.int64)
    n = log.trials["n_steps"].astype(np.int64)
    assert first[0] == 0
    assert np.array_equal(first[1:], first[:-1] + n[:-1])
    assert first[-1] + n[-1] == len(log.steps)
    assert np.array_equal(log.steps["step"], np.arange(len(log.steps)))


def test_error_is_target_minus_output_where_the_target_is_a_number(log_path):
    steps = read_log(log_path).steps
    target, output, error = (steps[f].astype(np.float64) for f in ("target", "output", "error"))
    has = np.isfinite(target)
    assert has.any() and (~has).any()  # imitation and transfer steps, and recall and test
    assert np.allclose(error[has], target[has] - output[has], rtol=0, atol=1e-6)
    assert np.isnan(error[~has]).all()


def test_the_data_section_crc_covers_every_byte_before_data_end(smoke_log):
    data = smoke_log.read_bytes()
    data_end = next(r for r in _records(smoke_log) if isinstance(r, DataEnd))
    start = data.rindex(struct.pack("<BQI", Opcode.DATA_END, 4, data_end.data_section_crc))
    assert zlib.crc32(data[:start]) == data_end.data_section_crc
