"""A chunked, indexed MCAP file written block-wise instead of one call per message.

``mcap.Writer.add_message`` builds a Python record per message, which alone would cost a good
share of a logged step.  Our messages come in blocks of equal-length payloads, so a block's
Message records are one uint8 array built in one pass (message_records.py: the 31-byte record
header, then the payload, assembled straight from the caller's rows where it says how) and a
chunk's Message Index record is two numpy columns, built on the chunk thread.  The rarer
records (header, schemas, channels, metadata, chunk, summary, footer) are serialised by
``mcap.records`` so their layout is the library's, not ours.

The chunk layout is ours to choose, and chosen so that reading is trivial: every channel has
chunks of its own.  A /step chunk is then /step Message records of one length back to back,
one ``np.frombuffer`` for a reader (logging/chunk_rows.py), and the /trial rows of a log are
the trial chunks' bytes alone.  When one channel's open chunk is full, every open chunk is
closed, in channel order, so a killed run loses no more trials than steps.

Integrity: the chunk CRCs, the data section CRC in Data End (every byte before it, computed
incrementally over the bytes as they are written) and the summary CRC in the footer are
filled, so a reader can tell a changed byte anywhere in a finished file (records.py).

Crash safety is a matter of write order: schemas, channels and metadata go to the data section
before any chunk, and each chunk is written whole and flushed to the OS before the next one is
written, so a SIGKILLed process leaves a valid prefix that loses only the chunks being filled
and, while full ones are compressed and written, the ones before them.  If a write is
interrupted (Ctrl-C inside ``write``, a full disk), the file is cut back to the last record
written whole before anything else is appended.

Compressing and writing the closed chunks happens on one background thread (``background``),
one hand-over at a time and in order, so the file's bytes are the same either way: zstd, the
CRC and the write release the GIL, and the control loop steps on meanwhile.  Every other
record is appended by the caller's thread once the chunks in flight are written.
"""

from __future__ import annotations

import os
import struct
import threading
import zlib
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from grounding.core import files, lock
from grounding.core.signals import sigint_deferred
from grounding.logging import message_records
from grounding.logging.cdr import Gather
from grounding.logging.chunk_lane import Lane
from grounding.logging.errors import LogExistsError, LogWriteError
from grounding.logging.mcap_layout import MAGIC, Compressor
from grounding.logging.message_records import Part


def _record(rec) -> bytes:
    builder = RecordBuilder()
    rec.write(builder)
    return builder.end()


def _in_worker() -> bool:
    return threading.current_thread().name.startswith(WORKER)


WORKER = "mcap-chunks"  # the background thread's name


class McapContainer:
    """Appends MCAP records to a new file; knows records and chunks, nothing about steps."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        library: str,
        profile: str = "ros2",
        chunk_size: int = 1 << 20,
        compression: str = "zstd",
        compression_level: int | None = None,
        background: bool = True,
    ):
        self.path = Path(path)
        self._executor = ThreadPoolExecutor(1, WORKER) if background else None
        self._inflight: Future | None = None
        self.chunk_size = int(chunk_size)
        self._compress = Compressor(compression, compression_level)
        try:
            # created where nothing is, a symbolic link included (grounding.core.files), and
            # locked while it is written, so that no other process clears it away
            fd = files.create_new(self.path)
        except FileExistsError:
            what = "a symbolic link" if self.path.is_symlink() else "an existing log"
            raise LogExistsError(f"refusing to overwrite {what}, {self.path}") from None
        except OSError as exc:
            raise self._error("cannot create", exc) from None
        lock.lock_file(fd)
        # unbuffered: every record reaches the OS whole when _append returns, and nothing
        # half-written lingers in a Python buffer to be flushed after an error
        self._file = open(fd, "wb", buffering=0)  # noqa: SIM115
        self._end = 0  # file offset after the last record written whole
        self._crc = 0  # CRC-32 of the file's bytes up to _end: Data End's data section CRC
        self._torn = False  # a write stopped part-way: cut back to _end before the next one
        self._closed = False
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._channel_counts: dict[int, int] = {}
        self._metadata_index: list[MetadataIndex] = []
        self._chunk_index: list[ChunkIndex] = []
        self._message_count = 0
        self._start_time: int | None = None
        self._end_time = 0
        self._lanes: dict[int, Lane] = {}  # the open chunks, by channel
        self._append(MAGIC + _record(Header(profile=profile, library=library)))

    # -- records outside chunks -------------------------------------------------------------

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._append(_record(schema))
        return schema.id

    def add_channel(
        self, topic: str, schema_id: int, message_encoding: str, metadata: dict | None = None
    ) -> int:
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._channels.append(channel)
        self._channel_counts[channel.id] = 0
        self._append(_record(channel))
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self.flush_chunk()  # keeps every record of the data section in file order
        self.drain()
        rec = _record(Metadata(name=name, metadata=dict(data)))
        offset = self._end
        self._append(rec)
        self._metadata_index.append(MetadataIndex(offset=offset, length=len(rec), name=name))

    # -- messages ---------------------------------------------------------------------------

    def add_messages(self, channel_id: int, payloads: np.ndarray, log_time: np.ndarray,
                     gather: Gather | None = None) -> None:
        """Equal-length payloads ``(n, size)`` uint8 with their log times (uint64), into the
        open chunk; or, given ``gather``, rows of one fixed-size dtype that it assembles the
        payloads from (logging/message_records.py).

        Times must not decrease within or across calls; the caller checks (it knows why).
        """
        if len(payloads):
            self.add_parts([Part(channel_id, payloads, log_time, gather)])

    def add_parts(self, parts: list[Part]) -> None:
        """Several channels' messages in one call: each channel's into the open chunk of its
        own (at equal times in the order of ``parts``), the bytes one ``add_messages`` call
        per message run in that order would give, where a batch of them costs one call.
        When one channel's chunk is full, every open chunk is closed (``flush_chunk``).  Empty
        parts are skipped; the callers' arrays are not kept."""
        parts = [p for p in parts if len(p.rows)]
        if not parts:
            return
        for channel_id in dict.fromkeys(p.channel_id for p in parts):
            self._lane(channel_id).add([p for p in parts if p.channel_id == channel_id],
                                       self._channel_counts[channel_id])
        for p in parts:
            self._channel_counts[p.channel_id] += len(p.rows)
            self._message_count += len(p.rows)
        t0 = min(int(p.log_time[0]) for p in parts)
        if self._start_time is None:
            self._start_time = t0
        self._end_time = max([self._end_time] + [int(p.log_time[-1]) for p in parts])
        if any(lane.size >= self.chunk_size for lane in self._lanes.values()):
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Close the open chunks (each channel's that holds a message) and hand them to the
        OS, in channel order: on the background thread, once the chunks before them are
        written (at most one hand-over in flight)."""
        if not self._lanes:
            return
        if self._executor is not None:
            self.drain()  # first: a Ctrl-C that cuts this wait short leaves the chunks open
        jobs = [self._lanes[cid] for cid in sorted(self._lanes)]
        self._lanes = {}
        if self._executor is None:
            self._write_chunks(jobs)
            return
        with sigint_deferred():  # the chunks are either handed over and in flight, or open
            try:
                self._inflight = self._executor.submit(self._write_chunks, jobs)
            except RuntimeError:  # the interpreter is exiting (a writer left open to the end):
                self._write_chunks(jobs)  # its pools take no more work, so this thread writes

    def drain(self) -> None:
        """Wait until the chunk in flight is written; its write's error is raised here.  A
        Ctrl-C during the wait is raised too, with the chunk still in flight, for finish()."""
        inflight = self._inflight
        if inflight is None:
            return
        try:
            inflight.result()
        except BaseException as exc:
            if inflight.done() and inflight.exception() is exc:  # the write's own error
                self._inflight = None
                self.abandon()  # as a failed write in this thread would
            raise
        self._inflight = None

    def _write_chunks(self, lanes: list[Lane]) -> None:
        for lane in lanes:
            self._write_chunk(lane)

    def _write_chunk(self, lane: Lane) -> None:
        data = b"".join(lane.pending)
        compressed = self._compress(data)
        chunk = _record(
            Chunk(
                compression=self._compress.name,
                data=compressed,
                message_start_time=lane.start,
                message_end_time=lane.end,
                uncompressed_crc=zlib.crc32(data),
                uncompressed_size=len(data),
            )
        )
        chunk_offset = self._end
        index = message_records.message_index(lane.channel_id, lane.index)
        self._append(chunk + index)
        self._chunk_index.append(
            ChunkIndex(
                message_start_time=lane.start,
                message_end_time=lane.end,
                chunk_start_offset=chunk_offset,
                chunk_length=len(chunk),
                message_index_offsets={lane.channel_id: chunk_offset + len(chunk)},
                message_index_length=len(index),
                compression=self._compress.name,
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )

    # -- end of file ------------------------------------------------------------------------

    def finish(self) -> None:
        """Last chunk, Data End, summary, footer; then close.  Safe to call twice."""
        if self._closed:
            return
        try:
            with sigint_deferred():  # a Ctrl-C while the file ends comes once it has ended
                self.flush_chunk()
                self.drain()
                self._append(_record(DataEnd(data_section_crc=self._crc)))
                self._append(self._summary())
                os.fsync(self._file.fileno())
        finally:
            self.abandon()

    def abandon(self) -> None:
        """Close without writing anything more: the file stays a readable, unfinished prefix."""
        if self._closed:
            return
        if self._executor is not None:  # let a chunk in flight land, whole or cut back
            self._executor.shutdown(wait=not _in_worker())
        self._closed = True
        try:
            self._file.close()
        except OSError:
            pass

    @property
    def closed(self) -> bool:
        return self._closed

    # -- internals --------------------------------------------------------------------------

    def _summary(self) -> bytes:
        start = self._end
        groups: list[tuple[int, bytes]] = [
            (Opcode.SCHEMA, b"".join(_record(s) for s in self._schemas)),
            (Opcode.CHANNEL, b"".join(_record(c) for c in self._channels)),
            (
                Opcode.STATISTICS,
                _record(
                    Statistics(
                        message_count=self._message_count,
                        schema_count=len(self._schemas),
                        channel_count=len(self._channels),
                        attachment_count=0,
                        metadata_count=len(self._metadata_index),
                        chunk_count=len(self._chunk_index),
                        message_start_time=self._start_time or 0,
                        message_end_time=self._end_time,
                        channel_message_counts=dict(self._channel_counts),
                    )
                ),
            ),
            (Opcode.CHUNK_INDEX, b"".join(_record(c) for c in self._chunk_index)),
            (Opcode.METADATA_INDEX, b"".join(_record(m) for m in self._metadata_index)),
        ]
        summary, offsets, pos = [], [], start
        for opcode, data in groups:
            if data:
                offsets.append(
                    _record(
                        SummaryOffset(group_opcode=opcode, group_start=pos, group_length=len(data))
                    )
                )
                summary.append(data)
                pos += len(data)
        offset_start = pos
        body = b"".join(summary) + b"".join(offsets)
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, start, offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(body))
        footer = _record(
            Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc)
        )
        return body + footer + MAGIC

    def _lane(self, channel_id: int) -> Lane:
        lane = self._lanes.get(channel_id)
        if lane is None:
            lane = self._lanes[channel_id] = Lane(channel_id)
        return lane

    def _append(self, data: bytes) -> None:
        if self._closed:
            raise LogWriteError(f"log {self.path} is already closed")
        try:
            if self._torn:
                self._cut_back()
            self._torn = True
            view = memoryview(data)
            while view:
                view = view[self._file.write(view) :]
            self._torn = False
        except OSError as exc:
            try:
                self._cut_back()
            except OSError:
                pass
            if not _in_worker():  # the worker's error closes the file where it is raised
                self.abandon()
            raise self._error("cannot write", exc) from None
        self._end += len(data)
        self._crc = zlib.crc32(data, self._crc)

    def _cut_back(self) -> None:
        # leave a clean prefix rather than half a record; seek/truncate raise on failure
        os.ftruncate(self._file.fileno(), self._end)
        self._file.seek(self._end)
        self._torn = False

    def _error(self, what: str, exc: OSError) -> LogWriteError:
        reason = exc.strerror or str(exc)  # pragma: no mutate (message text)
        return LogWriteError(f"{what} log {self.path}: {reason}")
