"""The log's chunk layout is the writer's, and it is what makes reading in part cheap: /step and
/trial have chunks of their own, so reading a replication's /trial reads the trial chunks (and
the file's head and summary) and not one byte of a step chunk, as counted by the reader."""

import io
from pathlib import Path

import numpy as np
import pytest
from fake_logs import write_fake_log
from fake_runs import FakeRun, write_fake_replication
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import ChunkIndex

from grounding.analysis import ScanStats, scan_trials
from grounding.logging import cdr, chunk_rows
from grounding.logging.chunks import LogChunks
from grounding.logging.integrity import FOOTER_SIZE
from grounding.logging.mcap_layout import MAGIC, MESSAGE_HEADER, RECORD_PREFIX
from grounding.logging.reader import read_log
from grounding.logging.records import Records


def chunk_index(path: Path) -> list[ChunkIndex]:
    """The summary's Chunk Index records, read by mcap's own record parser."""
    data = path.read_bytes()
    footer = data[-FOOTER_SIZE - len(MAGIC):]
    start = int.from_bytes(footer[RECORD_PREFIX:RECORD_PREFIX + 8], "little")  # summary_start
    return [ChunkIndex.read(ReadDataStream(io.BytesIO(data[body:end])))
            for op, body, end in Records(data, start=start) if op == Opcode.CHUNK_INDEX]


def trial_read_costs(path: Path) -> None:
    """Scanning /trial reads each trial chunk once and no step chunk."""
    log = read_log(path)
    with LogChunks(path, ScanStats()) as chunks:
        step, trial = chunks.channel("/step"), chunks.channel("/trial")
    index = chunk_index(path)
    by_channel = {cid: [c for c in index if set(c.message_index_offsets) == {cid}]
                  for cid in (step, trial)}
    assert sum(len(v) for v in by_channel.values()) == len(index) - 1  # and the robot's
    # a chunk, and its Message Index records after it
    step_bytes = sum(c.chunk_length + c.message_index_length for c in by_channel[step])
    assert by_channel[step] and by_channel[trial] and step_bytes > 0.9 * path.stat().st_size

    stats = ScanStats()
    trials = scan_trials(path, stats=stats).collect()
    assert trials["first_step"].to_list() == log.trials["first_step"].tolist()
    assert stats.chunks_read == len(by_channel[trial]) and stats.chunks_probed == 0
    # what was read: the head, the summary, the metadata and the trial chunks, nothing else
    assert stats.bytes_read <= path.stat().st_size - step_bytes
    assert stats.bytes_read >= sum(c.chunk_length for c in by_channel[trial])


def test_reading_trials_reads_only_the_trial_chunks(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_fake_replication(path, FakeRun(5, 10, 15, 50, replications=1), 0)
    trial_read_costs(path)


@pytest.mark.slow
def test_reading_trials_of_a_paper_replication_reads_only_the_trial_chunks(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_fake_replication(path, FakeRun(50, 100, 150, 100, replications=1), 0)
    assert len(read_log(path).trials) > 4000
    trial_read_costs(path)


def test_every_chunk_of_steps_or_trials_is_records_of_one_stride(tmp_path):
    """Each chunk but the robot's, decompressed, is one channel's Message records of one length
    back to back (the fast path's layout), and its size a whole number of them."""
    path = tmp_path / "rep-000.mcap"
    write_fake_log(path, 60, chunk_size=40_000)
    with LogChunks(path, ScanStats()) as log:
        layouts = log.walk.layouts()
        found = [chunk_rows.strided(log.read(ref), layouts) for ref in log.chunks]
    assert found[0] is None  # the robot's description
    channels = [channel for channel, _ in found[1:]]
    assert set(channels) == {log.channel("/step"), log.channel("/trial")}
    assert channels.count(log.channel("/step")) > 5
    blocks = [r for c, r in found[1:] if c == log.channel("/step")]
    assert {b.dtype.itemsize for b in blocks} == {MESSAGE_HEADER + cdr.STEP_LAYOUT.size}
    steps = np.concatenate([b["step"] for b in blocks])
    assert steps.tolist() == read_log(path).steps["step"].tolist()
