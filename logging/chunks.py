"""A log's chunks, found from its summary and read one at a time, with every byte counted.

``reader.read_log`` maps a whole file and walks it front to back: the right thing when every
step is wanted.  A lazy scan wants a few chunks of a 150 MB file, so this module finds them
without touching the rest: the footer points at the summary, whose Chunk Index records give
each chunk's offset, length and channels; a chunk is then read with one ``pread`` and
decompressed, or *probed*: decompressed only until the first record of one channel appears
(the first zstd block, a small part of a chunk), which is all a scan needs to learn where the chunk
stands in the curriculum.  ``ScanStats`` counts what was read, so the benchmarks and tests can
say how much of a log a query cost.

Any valid MCAP file that holds this project's channels and metadata is read, however it was
written: by this project's writer, or rewritten by another (``mcap recover``, ``mcap filter``,
mcap's own Writer), with chunks of any size or none.  Where the summary says all (its chunk
index, channels and metadata index), nothing else is read; otherwise (a file never finished,
a summary without them) the data section's records are walked, as the reader walks them, to
find the chunks and the schemas, channels and metadata outside them, and the Message records
outside any chunk (an unchunked file), which are read in spans as if each were a chunk.
Channels that only a chunk holds are found by reading the chunks in order until they appear.
How the file ends (finished, unfinished or damaged) is logging/integrity.py's judgement.
"""

from __future__ import annotations

import io
import mmap
import os
import struct
import threading
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import ChunkIndex

from grounding.core import inputs
from grounding.logging import integrity
from grounding.logging.errors import LogFormatError
from grounding.logging.integrity import FOOTER_SIZE
from grounding.logging.log_names import STEP_TOPIC, TRIAL_TOPIC
from grounding.logging.mcap_layout import MAGIC, RECORD_PREFIX
from grounding.logging.reader import _Walk
from grounding.logging.records import Records

PROBE_STEP = 16 << 10  # bytes of a chunk read at a time while probing it
SPAN = 1 << 20  # bytes of Message records outside chunks read as one span
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, CRC
_u32 = struct.Struct("<I").unpack_from
_u64 = struct.Struct("<Q").unpack_from
_u16 = struct.Struct("<H").unpack_from


@dataclass
class ScanStats:
    """What scans read, summed over every file and every ``collect`` that was given it."""

    bytes_read: int = 0  # bytes read from the log files (head, summary, chunks, probes)
    bytes_checked: int = 0  # bytes only a CRC was computed over (LogChunks.check_crcs)
    files: int = 0  # log files opened
    files_skipped: int = 0  # log files a predicate ruled out before anything was read
    chunks_total: int = 0  # chunks holding the scanned channel, in the files opened
    chunks_read: int = 0  # chunks decompressed whole
    chunks_probed: int = 0  # chunks of which only the beginning was decompressed
    rows: int = 0  # rows whose fields were copied out, before the predicate
    fields: set[str] = field(default_factory=set)  # message fields decoded
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def add(self, **counts: int) -> None:
        with self._lock:  # chunks are read ahead in threads (logging/selective.py)
            for name, n in counts.items():
                setattr(self, name, getattr(self, name) + n)


@dataclass(frozen=True)
class ChunkRef:
    """One Chunk record of a file, or a span of Message records outside any chunk (``raw``):
    where it is and which channels have messages in it."""

    offset: int
    length: int
    channels: frozenset[int] | None  # None: unknown (no message index, or it was cut off)
    raw: bool = False  # records in the data section itself, not compressed in a chunk

    def holds(self, channel: int) -> bool:
        return self.channels is None or channel in self.channels


def _inflater(compression: str, path: Path) -> Callable[[bytes], bytes]:
    """An incremental decompressor: fed compressed bytes, returns what they decompress to."""
    if compression == "zstd":
        return zstandard.ZstdDecompressor().decompressobj().decompress
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress
    if compression == "":
        return bytes
    raise LogFormatError(f"{path}: unknown chunk compression {compression!r}")


class LogChunks:
    """An open log: its channels and metadata (from its head), its chunks (from its summary,
    or from its records if it was never finished), and reads of single chunks."""

    def __init__(self, path: str | os.PathLike, stats: ScanStats, *, verify_crc: bool = False):
        self.path = Path(path)
        self.stats = stats
        self.verify_crc = verify_crc
        self.complete = False
        self.why = ""
        self._walk = _Walk(self.path, verify_crc)
        self._fd = -1
        try:
            self._fd = inputs.open_regular(self.path, "log")
        except inputs.InputError as e:
            raise LogFormatError(str(e)) from None
        try:
            self.size = os.fstat(self._fd).st_size
            if self._pread(len(MAGIC), 0) != MAGIC:
                raise LogFormatError(f"{self.path}: not an MCAP file")
            with mmap.mmap(self._fd, 0, access=mmap.ACCESS_READ) as mapped:
                end = integrity.ending(mapped, self.path)  # damage raises here
            self.complete, self.why, self._ending = end.complete, end.why, end
            chunks = self._from_summary() if end.complete else None
            self.chunks = self._from_records() if chunks is None else chunks
            if self.channel(STEP_TOPIC) < 0 or self.channel(TRIAL_TOPIC) < 0:
                self._channels_in_chunks()
            self._walk.check_version(self.why)
        except BaseException:
            self.close()
            raise
        stats.add(files=1)

    # -- what the walk of the head found ----------------------------------------------------

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        return self._walk.metadata

    @property
    def walk(self) -> _Walk:
        """The reader's record parser, primed with this file's channels (``rows_of``)."""
        return self._walk

    def channel(self, topic: str) -> int:
        """The channel id of one of the writer's topics (-1: the file has no such channel)."""
        attribute = {"/step": "step_channel", "/trial": "trial_channel"}[topic]
        return getattr(self._walk, attribute)

    # -- reading ----------------------------------------------------------------------------

    def read(self, ref: ChunkRef) -> bytes:
        """The chunk's records, decompressed whole (and CRC-checked if asked); a raw span's
        records as they are."""
        record = self._pread(ref.length, ref.offset)
        self.stats.add(chunks_read=1)
        if ref.raw:
            return record
        compression, start, size, crc = self._chunk_head(record, ref)
        n = _u64(record, start - 8)[0]
        body = memoryview(record)[start : start + n]
        try:
            if compression == "zstd":
                data = zstandard.ZstdDecompressor().decompress(body, max_output_size=size)
            else:
                data = _inflater(compression, self.path)(body)
        except (zstandard.ZstdError, RuntimeError, ValueError) as e:
            raise self._fail(ref, f"does not decompress ({e})") from None
        if len(data) != size:
            raise self._fail(ref, f"decompressed to {len(data)} bytes, expected {size}")
        if self.verify_crc and crc and zlib.crc32(data) != crc:
            raise self._fail(ref, "CRC mismatch")
        return data

    def first_record(self, ref: ChunkRef, channel: int) -> bytes | None:
        """The first Message record of ``channel`` in the chunk, decompressing only as far as
        it; None if the chunk has none."""
        self.stats.add(chunks_probed=1)
        head = self._pread(min(PROBE_STEP, ref.length), ref.offset)
        if ref.raw:
            inflate, start, end = bytes, 0, ref.length
        else:
            compression, start, _, _ = self._chunk_head(head, ref)
            inflate = _inflater(compression, self.path)
            end = start + _u64(head, start - 8)[0]
        out = bytearray(inflate(head[start:end]))
        fed, p = len(head), 0
        while True:
            if p + RECORD_PREFIX + 2 <= len(out):
                op, length = out[p], _u64(out, p + 1)[0]
                stop = p + RECORD_PREFIX + length
                if op == Opcode.MESSAGE and _u16(out, p + RECORD_PREFIX)[0] == channel:
                    if stop <= len(out):
                        return bytes(out[p:stop])
                elif stop <= len(out):
                    p = stop
                    continue
            if fed >= end:
                return None
            more = self._pread(min(PROBE_STEP, end - fed), ref.offset + fed)
            fed += len(more)
            try:
                out += inflate(more)
            except (zstandard.ZstdError, RuntimeError, ValueError) as e:
                raise self._fail(ref, f"does not decompress ({e})") from None

    def check_crcs(self) -> None:
        """The CRCs of the file's end (its data section's, its summary's), as a whole read
        checks them: one pass over the bytes, nothing decompressed (integrity.check)."""
        with mmap.mmap(self._fd, 0, access=mmap.ACCESS_READ) as mapped:
            integrity.check(mapped, self.path, self._ending)
        self.stats.add(bytes_checked=self.size)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> LogChunks:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------

    def _pread(self, n: int, offset: int) -> bytes:
        data = os.pread(self._fd, n, offset)
        self.stats.add(bytes_read=len(data))
        return data

    def _fail(self, ref: ChunkRef, why: str) -> LogFormatError:
        return LogFormatError(f"{self.path}: chunk at offset {ref.offset} {why}")

    def _chunk_head(self, record: bytes, ref: ChunkRef) -> tuple[str, int, int, int]:
        """(compression, offset of the compressed records, uncompressed size, CRC)."""
        try:
            if record[0] != Opcode.CHUNK:
                raise struct.error
            _, _, size, crc = _CHUNK_HEAD.unpack_from(record, RECORD_PREFIX)
            n = _u32(record, RECORD_PREFIX + _CHUNK_HEAD.size)[0]
            p = RECORD_PREFIX + _CHUNK_HEAD.size + 4
            compression = record[p : p + n].decode()
        except (struct.error, IndexError, UnicodeDecodeError):
            raise self._fail(ref, "is not a Chunk record") from None
        return compression, p + n + 8, size, crc

    def _record(self, buf, op: int, body: int) -> None:
        if op == Opcode.SCHEMA:
            self._walk.schema(buf, body)
        elif op == Opcode.CHANNEL:
            self._walk.channel(buf, body)
        elif op == Opcode.METADATA:
            self._walk.metadata_record(buf, body)

    def _from_summary(self) -> list[ChunkRef] | None:
        """The chunks listed in the summary, with its schemas, channels and metadata (read
        through its metadata index); None where the summary lacks any of them (the data
        section is walked instead).  The file is a finished one (integrity.ending)."""
        tail = FOOTER_SIZE + len(MAGIC)
        footer = self._pread(tail, self.size - tail)
        start, _, crc = struct.unpack_from("<QQI", footer, RECORD_PREFIX)
        if not start:
            return None
        summary = self._pread(self.size - tail - start, start)
        if crc and zlib.crc32(footer[: RECORD_PREFIX + 16], zlib.crc32(summary)) != crc:
            raise LogFormatError(f"{self.path}: summary CRC mismatch (a changed byte?)")
        chunks, metadata = [], []
        for op, body, end in Records(summary, start=0):
            if op == Opcode.CHUNK_INDEX:
                index = ChunkIndex.read(ReadDataStream(io.BytesIO(summary[body:end])))
                chunks.append(ChunkRef(index.chunk_start_offset, index.chunk_length,
                                       frozenset(index.message_index_offsets) or None))
            elif op == Opcode.METADATA_INDEX:
                metadata.append((_u64(summary, body)[0], _u64(summary, body + 8)[0]))
            else:
                self._record(summary, op, body)
        if not chunks or not metadata:
            return None
        for offset, length in metadata:
            record = self._pread(length, offset)
            if record[:1] != bytes([Opcode.METADATA]):
                raise LogFormatError(f"{self.path}: its metadata index points at offset "
                                     f"{offset}, where there is no Metadata record")
            self._record(record, Opcode.METADATA, RECORD_PREFIX)
        chunks.sort(key=lambda c: c.offset)
        return chunks

    def _from_records(self) -> list[ChunkRef]:
        """Walk the data section's records to its Data End or the last complete record: its
        chunks, the schemas, channels and metadata outside them, and spans of the Message
        records outside any chunk.  A chunk's channels are its Message Index records; they
        are known once the walk is past them (none, or a cut among them: unknown)."""
        chunks: list[ChunkRef] = []
        channels: set[int] | None = None  # of the last chunk, while its indexes are walked
        span: list[int] = []  # start, end of the raw records being gathered into a span

        def close_span() -> None:
            if span:
                chunks.append(ChunkRef(span[0], span[1] - span[0], None, raw=True))
                span.clear()

        with mmap.mmap(self._fd, 0, access=mmap.ACCESS_READ) as mapped:
            records = Records(mapped)
            for op, body, end in records:
                self.stats.add(bytes_read=RECORD_PREFIX)
                if op == Opcode.MESSAGE_INDEX and channels is not None:
                    channels.add(_u16(mapped, body)[0])
                    continue
                if channels is not None:
                    chunks[-1] = ChunkRef(chunks[-1].offset, chunks[-1].length,
                                          frozenset(channels) or None)
                    channels = None
                start = body - RECORD_PREFIX
                if op == Opcode.MESSAGE:
                    if span and span[1] == start and end - span[0] <= SPAN:
                        span[1] = end
                    else:
                        close_span()
                        span[:] = [start, end]
                    continue
                close_span()
                if op == Opcode.CHUNK:
                    chunks.append(ChunkRef(start, end - start, None))
                    channels = set()
                elif op in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA):
                    self.stats.add(bytes_read=end - body)
                    self._record(mapped, op, body)
            close_span()
            if channels is not None and records.complete:
                chunks[-1] = ChunkRef(chunks[-1].offset, chunks[-1].length,
                                      frozenset(channels) or None)
        return chunks

    def _channels_in_chunks(self) -> None:
        """The writer's channels, where only the chunks hold them (mcap's Writer puts a
        channel in the chunk of its first message): the chunks' records are read in order
        until both channels are known, or every chunk has been looked at."""
        for ref in self.chunks:
            if ref.raw:
                continue
            data = self.read(ref)
            for op, body, _ in Records(data, start=0):
                if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    self._record(data, op, body)
            if self.channel(STEP_TOPIC) >= 0 and self.channel(TRIAL_TOPIC) >= 0:
                return
