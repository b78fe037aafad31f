"""Reading single chunks of a log: found from the summary (or, unfinished, from the records),
probed for their first record under every compression, bisected by key, bytes counted."""

import threading

import numpy as np
import pytest
from fake_logs import FAKE_URDF, FAKE_WORDS, trial_row, write_fake_log

from grounding.logging import schema
from grounding.logging.chunks import LogChunks, ScanStats
from grounding.logging.errors import LogFormatError
from grounding.logging.mcap_layout import MESSAGE_HEADER
from grounding.logging.selective import INF, STEPS, TRIALS, KeyFilter, LogScan, ahead, keys
from grounding.logging.writer import McapLogWriter


def _first_rows(log: LogChunks, stream) -> list[tuple[bytes, int] | None]:
    """The first row of ``stream`` in each chunk (its payload and log time), from a whole
    read of it."""
    scan = LogScan(log, stream)
    out = []
    for planned in scan.plan(None):
        block = next(scan.blocks([planned]), None)
        out.append(None if block is None else
                   (block[:1].tobytes()[MESSAGE_HEADER:], int(block["log_time"][0])))
    return out


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_a_probe_finds_the_first_record_of_a_chunk(tmp_path, compression):
    path = tmp_path / "log.mcap"
    write_fake_log(path, 60, chunk_size=30_000, compression=compression)
    with LogChunks(path, ScanStats()) as log:
        assert log.complete and len(log.chunks) > 5
        for stream in (STEPS, TRIALS):
            scan = LogScan(log, stream)
            whole = _first_rows(log, stream)
            for ref, expected in zip(scan.chunks, whole, strict=True):
                record = log.first_record(ref, scan.channel)
                time = int.from_bytes(record[MESSAGE_HEADER - 16:MESSAGE_HEADER - 8], "little")
                assert expected == (record[MESSAGE_HEADER:], time)


def test_a_probe_reads_only_the_start_of_a_big_chunk(tmp_path):
    path = tmp_path / "log.mcap"
    write_fake_log(path, 60)  # 1 MiB chunks of steps
    stats = ScanStats()
    with LogChunks(path, stats) as log:
        scan = LogScan(log, STEPS)
        ref = scan.chunks[0]
        before = stats.bytes_read
        log.first_record(ref, scan.channel)
        assert stats.bytes_read - before < ref.length / 3


def _stages_log(path, stages: list[int], chunk_size: int, **metadata):
    """A log of 100-step trials of the given stages (epoch = trial index)."""
    with McapLogWriter(path, urdf=FAKE_URDF, words=FAKE_WORDS, metadata=metadata,
                       chunk_size=chunk_size) as writer:
        for i, stage in enumerate(stages):
            block = schema.empty_steps(100)
            block["step"] = np.arange(100 * i, 100 * (i + 1))
            block["stage"], block["epoch"] = stage, i
            times = (block["step"].astype(np.int64) + 1) * 1000
            writer.write_steps(block, times)
            writer.write_trial(trial_row(block), int(times[-1]))


def _stage_filter(stage: int) -> KeyFilter:
    lo, hi = stage << 16, (stage + 1) << 16

    def wanted(a, b):
        return a < hi and b >= lo

    def every(a, b):
        return a >= lo and b < hi

    return KeyFilter(wanted, every)


def test_bisection_reads_the_chunks_of_one_stage(tmp_path):
    path = tmp_path / "log.mcap"
    _stages_log(path, [0] * 30 + [1] * 30 + [2] * 30 + [3] * 4, chunk_size=40_000)
    stats = ScanStats()
    with LogChunks(path, stats) as log:
        scan = LogScan(log, STEPS)
        plan = scan.plan(_stage_filter(1))
        rows = np.concatenate(list(scan.blocks(plan)))
    got = rows["step"][rows["stage"] == 1]
    assert got.tolist() == list(range(3000, 6000))
    assert len(plan) < len(scan.chunks) / 2 and 0 < stats.chunks_probed < len(scan.chunks)


def test_a_read_chunk_out_of_order_is_an_error(tmp_path):
    """Stage 2, then 1, then 2 again, in a log that does not say it is unordered: the chunk
    that steps back is read for a stage-2 query, and the scan fails instead of trusting an
    order the log does not have."""
    path = tmp_path / "log.mcap"
    _stages_log(path, [0] * 10 + [2, 1] + [2] * 10, chunk_size=40_000)
    with LogChunks(path, ScanStats()) as log:
        scan = LogScan(log, STEPS)
        with pytest.raises(LogFormatError, match="not in curriculum order"):
            list(scan.blocks(scan.plan(_stage_filter(2))))


def test_a_probe_out_of_order_falls_back_to_every_chunk(tmp_path):
    path = tmp_path / "log.mcap"
    _stages_log(path, [0] * 20 + [3] * 20 + [1] * 20, chunk_size=40_000)
    with LogChunks(path, ScanStats()) as log:
        scan = LogScan(log, STEPS)
        plan = scan.plan(_stage_filter(3))
        assert len(plan) == len(scan.chunks)
        rows = np.concatenate(list(scan.blocks(plan)))
    assert (rows["stage"] == 3).sum() == 2000


def test_an_unordered_log_is_read_whole(tmp_path):
    path = tmp_path / "log.mcap"
    _stages_log(path, [3, 1, 1, 3, 2] * 10, chunk_size=40_000, talk={"session": "t"})
    with LogChunks(path, ScanStats()) as log:
        scan = LogScan(log, STEPS)
        assert not scan.ordered
        assert len(scan.plan(_stage_filter(3))) == len(scan.chunks)
        assert scan.plan(KeyFilter(lambda a, b: False, lambda a, b: False)) == []


def test_an_unfinished_log_lists_its_complete_chunks(tmp_path):
    path = tmp_path / "log.mcap"
    write_fake_log(path, 60, chunk_size=30_000)
    with LogChunks(path, ScanStats()) as whole:
        chunks = whole.chunks
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    mid = chunks[len(chunks) // 2]
    cut.write_bytes(data[: mid.offset + mid.length + 20])  # inside its message index
    with LogChunks(cut, ScanStats()) as log:
        assert not log.complete and "cut off" in log.why
        assert [c.offset for c in log.chunks] == [c.offset for c in chunks[: len(chunks) // 2
                                                                           + 1]]
        assert log.chunks[:-1] == chunks[: len(chunks) // 2]
        assert log.chunks[-1].channels is None  # its message index was cut: read it anyway


def test_keys_order_stage_then_epoch():
    rows = np.zeros(3, dtype=[("stage", "u1"), ("epoch", "u2")])
    rows["stage"], rows["epoch"] = [0, 0, 1], [7, 65535, 0]
    k = keys(rows)
    assert (np.diff(k) > 0).all() and k[-1] == 1 << 16
    assert INF > k[-1]


def test_read_ahead_stops_reading_when_its_consumer_stops():
    calls = []
    reads = ahead(lambda i: calls.append(i) or i, list(range(50)), workers=2, queued=2)
    assert next(reads) == 0
    reads.close()
    assert len(calls) <= 3  # what was queued when the first came back; the rest never read


def test_read_ahead_can_be_closed_from_one_of_its_own_threads():
    """polars may drop a scan's generator in any thread, one of the read-ahead pool's too:
    closing it there must not wait for that very thread."""
    ready, done, errors = threading.Event(), threading.Event(), []

    def read(i):
        if i == 1:
            ready.wait()
            try:
                reads.close()
            except Exception as e:  # the failure under test
                errors.append(e)
            done.set()
        return i

    reads = ahead(read, list(range(5)), workers=2, queued=2)
    assert next(reads) == 0
    ready.set()
    assert done.wait(60)
    assert errors == []
