"""The MCAP container and its compressors, read back by the mcap library itself.

Written for the mutation run (bench/mutation.py, docs/TESTING.md): a few messages on two
channels written with logging/container.py and read with mcap-python's own reader and record
classes, so that what a mutant of the container changes in a header, a sequence, a time, the
statistics, a chunk's size threshold or the write order shows in milliseconds; and the
compressors' settings (level, zstd's frame checksum) that no round trip can see.
"""

import errno
import io
import threading

import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Header, Statistics
from mcap.stream_reader import StreamReader

from grounding.logging.container import McapContainer
from grounding.logging.errors import LogWriteError
from grounding.logging.mcap_layout import Compressor

DT = 1_000_000  # 1 ms in ns


def _payloads(n, size=16, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (n, size), dtype=np.uint8)


def _write(path, blocks, **kwargs):
    """blocks: (channel 1 or 2, n, first step); returns the finished container's path."""
    c = McapContainer(path, library="test", background=False, **kwargs)
    sid = c.add_schema("s", "ros2msg", b"uint8[16] data")
    ids = {1: c.add_channel("/a", sid, "cdr"), 2: c.add_channel("/b", sid, "cdr")}
    for channel, n, first in blocks:
        times = (np.arange(first, first + n, dtype=np.int64) + 1) * DT
        c.add_messages(ids[channel], _payloads(n, seed=first), times)
    c.finish()
    return path


def _records(path):
    return list(StreamReader(io.BytesIO(path.read_bytes()), skip_magic=False).records)


def test_messages_read_back_with_their_channel_sequence_and_times(tmp_path):
    path = _write(tmp_path / "a.mcap", [(1, 5, 0), (2, 3, 5), (1, 4, 8)])
    with open(path, "rb") as f:
        got = [(ch.topic, m.sequence, m.log_time, m.publish_time, bytes(m.data))
               for _, ch, m in make_reader(f).iter_messages(log_time_order=True)]
    expect = ([("/a", i, (i + 1) * DT) for i in range(5)] + [("/b", i, (6 + i) * DT)
                                                            for i in range(3)]
              + [("/a", 5 + i, (9 + i) * DT) for i in range(4)])
    assert [(t, s, lt) for t, s, lt, _, _ in got] == expect
    assert all(lt == pt for _, _, lt, pt, _ in got)
    data = [d for *_, d in got]
    assert data[:5] == [bytes(r) for r in _payloads(5, seed=0)]
    assert data[8:] == [bytes(r) for r in _payloads(4, seed=8)]


def test_the_header_and_the_statistics(tmp_path):
    path = _write(tmp_path / "a.mcap", [(1, 5, 2), (2, 3, 7)])
    records = _records(path)
    (header,) = [r for r in records if isinstance(r, Header)]
    assert header.profile == "ros2" and header.library == "test"
    (stats,) = [r for r in records if isinstance(r, Statistics)]
    assert stats.message_count == 8 and stats.channel_message_counts == {1: 5, 2: 3}
    assert stats.message_start_time == 3 * DT and stats.message_end_time == 10 * DT
    assert (stats.schema_count, stats.channel_count, stats.attachment_count,
            stats.metadata_count, stats.chunk_count) == (1, 2, 0, 0, 2)  # a chunk a channel


def test_a_log_without_messages_has_zero_times(tmp_path):
    path = _write(tmp_path / "a.mcap", [])
    (stats,) = [r for r in _records(path) if isinstance(r, Statistics)]
    assert stats.message_count == 0 and stats.message_start_time == 0
    assert stats.message_end_time == 0 and stats.chunk_count == 0


def test_each_chunk_says_the_times_of_its_own_messages(tmp_path):
    # 31 + 16 = 47 bytes a message: 3 messages fill a 141-byte chunk exactly
    path = _write(tmp_path / "a.mcap", [(1, 3, 0), (1, 2, 3), (1, 1, 5)], chunk_size=141)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert [(c.message_start_time, c.message_end_time) for c in chunks] == [
        (1 * DT, 3 * DT), (4 * DT, 6 * DT)]
    assert summary.statistics.message_start_time == DT


def test_a_chunk_is_closed_when_it_reaches_its_size_exactly(tmp_path):
    one = _write(tmp_path / "a.mcap", [(1, 3, 0)], chunk_size=141)
    two = _write(tmp_path / "b.mcap", [(1, 3, 0), (1, 1, 3)], chunk_size=141)
    three = _write(tmp_path / "c.mcap", [(1, 2, 0), (1, 1, 2)], chunk_size=142)
    counts = []
    for path in (one, two, three):
        with open(path, "rb") as f:
            counts.append(len(make_reader(f).get_summary().chunk_indexes))
    assert counts == [1, 2, 1]


def test_every_record_reaches_the_file_when_it_is_appended(tmp_path):
    path = tmp_path / "a.mcap"
    c = McapContainer(path, library="test", background=False)
    size = path.stat().st_size
    assert size > 8  # the magic and the header, unbuffered
    c.add_schema("s", "ros2msg", b"x" * 100)
    assert path.stat().st_size > size + 100
    c.abandon()


def test_a_container_without_background_writes_on_the_callers_thread(tmp_path):
    before = {t.name for t in threading.enumerate()}
    path = tmp_path / "a.mcap"
    c = McapContainer(path, library="test", background=False)
    ch = c.add_channel("/a", c.add_schema("s", "ros2msg", b""), "cdr")
    size = path.stat().st_size
    c.add_messages(ch, _payloads(3), np.array([1, 2, 3]) * DT)
    c.flush_chunk()
    assert path.stat().st_size > size  # written before flush_chunk returned
    assert not {t.name for t in threading.enumerate()} - before
    c.finish()


def test_abandon_lets_the_chunk_in_flight_land(tmp_path):
    path = tmp_path / "a.mcap"
    c = McapContainer(path, library="test", compression_level=19)
    sid = c.add_schema("s", "ros2msg", b"")
    ch = c.add_channel("/a", sid, "cdr")
    n = 10_000  # 0.64 MB at zstd level 19: about a second to compress, so still in flight
    payloads = np.random.default_rng(0).integers(0, 4, (n, 64), dtype=np.uint8)
    c.add_messages(ch, payloads, (np.arange(n, dtype=np.int64) + 1) * DT)
    c.flush_chunk()  # handed to the background thread
    c.abandon()
    kinds = [type(r).__name__ for r in _records_prefix(path)]  # a chunk is read as its records
    assert kinds.count("Message") == n and kinds.count("MessageIndex") == 1


def _records_prefix(path):
    out = []
    try:
        for r in StreamReader(io.BytesIO(path.read_bytes()), skip_magic=False).records:
            out.append(r)
    except Exception:  # an unfinished file ends without a footer
        pass
    return out


def test_an_interrupted_write_is_cut_back_before_the_next(tmp_path):
    path = tmp_path / "a.mcap"
    c = McapContainer(path, library="test", background=False)
    real = c._file

    class Torn:
        def write(self, data):
            real.write(bytes(data)[: len(data) // 2])
            raise KeyboardInterrupt

        def __getattr__(self, name):
            return getattr(real, name)

    c._file = Torn()
    with pytest.raises(KeyboardInterrupt):
        c.add_schema("s", "ros2msg", b"y" * 50)
    c._file = real
    sid = c.add_schema("s", "ros2msg", b"z" * 50)
    ch = c.add_channel("/a", sid, "cdr")
    c.add_messages(ch, _payloads(2), np.array([DT, 2 * DT]))
    c.finish()
    kinds = [type(r).__name__ for r in _records(path)]  # every record whole, none half
    data = kinds[:kinds.index("DataEnd")]
    assert data.count("Schema") == 1  # the torn one was cut back
    with open(path, "rb") as f:
        assert len(list(make_reader(f).iter_messages())) == 2


class _Full:
    """A file on a full disk: a write lands half its bytes, then fails with ENOSPC."""

    def __init__(self, real):
        self.real = real

    def write(self, data):
        self.real.write(bytes(data)[: len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    def __getattr__(self, name):
        return getattr(self.real, name)


def test_a_failed_write_on_the_callers_thread_ends_the_log(tmp_path):
    """The write's own error, the half record cut back, the file closed: a later call refuses
    instead of writing on, and what is left is the readable prefix before the failure."""
    path = tmp_path / "a.mcap"
    c = McapContainer(path, library="test", background=False)
    sid = c.add_schema("s", "ros2msg", b"")
    c._file = _Full(c._file)
    with pytest.raises(LogWriteError, match="No space left on device"):
        c.add_channel("/a", sid, "cdr")
    assert c.closed
    c._file = c._file.real  # the disk has room again: the log stays closed all the same
    with pytest.raises(LogWriteError, match="already closed"):
        c.add_channel("/b", sid, "cdr")
    c.finish()  # a no-op on a closed log
    assert [type(r).__name__ for r in _records_prefix(path)] == ["Header", "Schema"]


def _failed_chunk_in_flight(path):
    """A container whose one chunk is handed to the worker, on a disk that is full."""
    c = McapContainer(path, library="test")
    sid = c.add_schema("s", "ros2msg", b"")
    ch = c.add_channel("/a", sid, "cdr")
    c._file = _Full(c._file)
    c.add_messages(ch, _payloads(3), np.array([1, 2, 3]) * DT)
    c.flush_chunk()  # handed to the worker, whose write fails
    return c


def test_a_failed_background_write_is_raised_by_the_callers_next_call(tmp_path):
    """The worker that fails to write a chunk leaves the file open: its error is raised, and
    the file closed, by the caller's next call, finish included, never lost."""
    path = tmp_path / "a.mcap"
    c = _failed_chunk_in_flight(path)
    assert c._inflight.exception() is not None  # waits for the worker, raises nothing here
    assert not c.closed
    with pytest.raises(LogWriteError, match="No space left on device"):
        c.finish()
    assert c.closed
    kinds = [type(r).__name__ for r in _records_prefix(path)]
    assert kinds == ["Header", "Schema", "Channel"]  # the half chunk cut back


def test_a_failed_background_write_ends_the_log_at_any_next_call(tmp_path):
    """Not only finish: the next call that waits for the chunk in flight raises its error
    and closes the log, and every call after that refuses as on a closed log."""
    path = tmp_path / "a.mcap"
    c = _failed_chunk_in_flight(path)
    with pytest.raises(LogWriteError, match="No space left on device"):
        c.add_metadata("m", {"k": "v"})  # waits for the failed chunk first
    assert c.closed
    c._file = c._file.real
    with pytest.raises(LogWriteError, match="already closed"):
        c.add_metadata("m", {"k": "v"})
    assert [type(r).__name__ for r in _records_prefix(path)] == ["Header", "Schema", "Channel"]


def test_the_compression_level_is_the_callers(tmp_path):
    data = np.random.default_rng(1).integers(0, 8, 200_000, dtype=np.uint8).tobytes()
    sizes = {}
    for level in (1, 19):
        c = McapContainer(tmp_path / f"{level}.mcap", library="t", compression_level=level,
                          background=False)
        c._append(c._compress(data))
        c.finish()
        sizes[level] = (tmp_path / f"{level}.mcap").stat().st_size
    assert sizes[19] < sizes[1]


# ------------------------------------------------------------------ the compressors
DATA = np.random.default_rng(2).integers(0, 16, 100_000, dtype=np.uint8).tobytes()


def test_zstd_defaults_to_level_1_with_a_frame_checksum():
    out = Compressor("zstd", None)(DATA)
    assert out == zstandard.ZstdCompressor(level=1, write_checksum=True).compress(DATA)
    assert out != zstandard.ZstdCompressor(level=3, write_checksum=True).compress(DATA)
    assert zstandard.get_frame_parameters(out).has_checksum
    assert zstandard.ZstdDecompressor().decompress(out) == DATA


def test_zstd_takes_its_level():
    assert Compressor("zstd", 12)(DATA) == zstandard.ZstdCompressor(
        level=12, write_checksum=True).compress(DATA)
    assert Compressor("zstd", 12)(DATA) != Compressor("zstd", None)(DATA)


def test_lz4_defaults_to_level_0_and_takes_its_level():
    import lz4.frame

    assert Compressor("lz4", None)(DATA) == lz4.frame.compress(DATA, compression_level=0)
    assert Compressor("lz4", 9)(DATA) == lz4.frame.compress(DATA, compression_level=9)
    assert Compressor("lz4", 9)(DATA) != Compressor("lz4", None)(DATA)
    assert lz4.frame.decompress(Compressor("lz4", 9)(DATA)) == DATA


def test_no_compression_is_the_bytes_and_a_bad_name_is_refused():
    assert Compressor("", None)(DATA) == DATA
    with pytest.raises(ValueError, match="compression must be one of"):
        Compressor("gzip", None)


def _u8(b, at):
    return int.from_bytes(b[at:at + 8], "little")


def test_every_index_points_at_its_record(tmp_path):
    """Each message index entry at the Message record of its time in the uncompressed chunk,
    each chunk index at its message indexes (and their total length), each summary offset at
    its group."""
    path = _write(tmp_path / "a.mcap", [(1, 3, 0), (2, 2, 3), (1, 4, 5), (2, 1, 9)],
                  chunk_size=47 * 6, compression="")
    b = path.read_bytes()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    # a chunk a channel, and both closed when /a's is full: /a's 7 and /b's 2, then /b's last
    assert len(summary.chunk_indexes) == 3
    assert [len(ci.message_index_offsets) for ci in summary.chunk_indexes] == [1, 1, 1]
    for ci in summary.chunk_indexes:
        at = ci.chunk_start_offset
        assert b[at] == 0x06  # Chunk
        name_len = int.from_bytes(b[at + 37:at + 41], "little")
        records_at = at + 41 + name_len + 8
        records = b[records_at:records_at + ci.uncompressed_size]
        total = 0
        for channel, offset in ci.message_index_offsets.items():
            assert b[offset] == 0x07  # MessageIndex
            length = _u8(b, offset + 1)
            total += 9 + length
            assert int.from_bytes(b[offset + 9:offset + 11], "little") == channel
            n = int.from_bytes(b[offset + 11:offset + 15], "little") // 16
            assert n > 0
            for k in range(n):
                t, o = _u8(b, offset + 15 + 16 * k), _u8(b, offset + 23 + 16 * k)
                assert records[o] == 0x05  # Message
                assert int.from_bytes(records[o + 9:o + 11], "little") == channel
                assert _u8(records, o + 15) == t
        assert ci.message_index_length == total
    from mcap.records import SummaryOffset

    offsets = [r for r in _records(path) if isinstance(r, SummaryOffset)]
    assert len(offsets) >= 4
    for so in offsets:
        assert b[so.group_start] == so.group_opcode


def test_a_log_is_locked_while_it_is_written_and_free_once_closed(tmp_path):
    """No other process (nor another descriptor of this one) may clear away a log being
    written (grounding.core.lock; experiment/runner.py's clear_attempt)."""
    from grounding.core import lock

    path = tmp_path / "held.mcap"
    c = McapContainer(path, library="test", background=False)
    assert not lock.remove_unless_held(path) and path.exists()
    c.finish()
    assert lock.remove_unless_held(path) and not path.exists()


@pytest.mark.parametrize("dangling", [False, True])
def test_a_log_is_never_created_through_a_link(tmp_path, dangling):
    from grounding.logging.errors import LogExistsError

    victim = tmp_path / "victim"
    if not dangling:
        victim.write_bytes(b"mine")
    (tmp_path / "log.mcap").symlink_to(victim)
    with pytest.raises(LogExistsError, match=r"refusing to overwrite a symbolic link, .*log"):
        McapContainer(tmp_path / "log.mcap", library="test", background=False)
    assert (victim.read_bytes() == b"mine") if not dangling else not victim.exists()
