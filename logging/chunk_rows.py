"""A chunk's messages as rows of one structured dtype: our own layout read with one
``np.frombuffer``, any other through the general walk.

Our writer gives each channel chunks of its own (logging/container.py), and a /step or /trial
message has one length, so one of its chunks, decompressed, is Message records of one stride
back to back: ``record_dtype`` (the record's header, then the payload's fields where CDR puts
them) over the whole buffer *is* the chunk's rows.  That layout is detected, never assumed:
``strided`` takes the first record's channel and length, and holds every record's opcode,
length and channel to them before it hands out the view; a chunk that is anything else (a
foreign writer's, with channels mixed and Schema and Channel records among the messages, or a
damaged one) is walked by ``records.walk_chunk`` and its rows gathered into the same dtype
(``gathered``), so every reader sees one kind of rows whichever way they were found.  A
reader's rows are then packed (``packed``: the layout's rows) or, where it asked for a few
fields, only those, written into one array as each chunk is read (``Selection``).
"""

from __future__ import annotations

import functools
import os
import struct

import numpy as np
from mcap.opcode import Opcode

from grounding.logging import cdr
from grounding.logging.mcap_layout import MESSAGE_HEADER, RECORD_PREFIX, message_record_dtype

_HEADER = message_record_dtype(0)
_u16 = struct.Struct("<H").unpack_from
_u64 = struct.Struct("<Q").unpack_from
_CDR = np.frombuffer(cdr.ENCAPSULATION, np.uint8)
_CDR_FIELD = cdr.HEADER_FIELD
# A Selection never reserves more than the machine's memory: more rows could not be read anyway
_MEMORY = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


@functools.cache
def record_dtype(layout: cdr.CdrLayout) -> np.dtype:
    """A Message record of ``layout``'s payload: the record header's fields (``log_time``
    among them), then the payload's (its CDR header included) at their offsets."""
    names = [n for n in _HEADER.names if n != "payload"]
    formats = [_HEADER.fields[n][0] for n in names]
    offsets = [_HEADER.fields[n][1] for n in names]
    for name in layout.wire.names:
        dtype, offset = layout.wire.fields[name][:2]
        names.append(name)
        formats.append(dtype)
        offsets.append(MESSAGE_HEADER + offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": MESSAGE_HEADER + layout.size})


def body_length(layout: cdr.CdrLayout) -> int:
    """A Message record's body length (the record less its opcode and length) of ``layout``."""
    return MESSAGE_HEADER - RECORD_PREFIX + layout.size


def strided(data, layouts: dict[int, cdr.CdrLayout]) -> tuple[int, np.ndarray] | None:
    """(channel, rows) where ``data`` (a decompressed chunk) is Message records of one of the
    channels of ``layouts`` alone, back to back at its layout's stride: a view of ``data``,
    no copy.  None for any other chunk (the general walk's)."""
    n = len(data)
    if n < MESSAGE_HEADER or data[0] != Opcode.MESSAGE:
        return None
    channel = _u16(data, RECORD_PREFIX)[0]
    layout = layouts.get(channel)
    if layout is None or _u64(data, 1)[0] != body_length(layout):
        return None
    dtype = record_dtype(layout)
    if n % dtype.itemsize:
        return None
    rows = np.frombuffer(data, dtype)
    if not ((rows["opcode"] == Opcode.MESSAGE).all()
            and (rows["record_length"] == body_length(layout)).all()
            and (rows["channel_id"] == channel).all()):
        return None
    return channel, rows


def gathered(data, starts: np.ndarray, layout: cdr.CdrLayout) -> np.ndarray:
    """The records of ``layout`` starting at ``starts`` of ``data``, copied into rows of
    ``record_dtype(layout)`` (a foreign chunk's, found by ``records.walk_chunk``)."""
    u8 = np.frombuffer(data, np.uint8)
    size = record_dtype(layout).itemsize
    rows = u8[np.asarray(starts, np.int64)[:, None] + np.arange(size)]
    return rows.reshape(-1).view(record_dtype(layout))


def headers_ok(rows: np.ndarray) -> bool:
    """Every row's payload starts with the CDR little-endian header 00 01 00 00."""
    return bool((rows[_CDR_FIELD] == _CDR).all())


def selected_dtype(dtype: np.dtype, names: tuple[str, ...]) -> np.dtype:
    """The fields ``names`` of ``dtype`` (a layout's rows, or its records), packed."""
    return np.dtype([(n, dtype.fields[n][0]) for n in names])


class Selection:
    """The fields ``names`` of a file's /step rows, chunk after chunk, in one array, and their
    log times.  The array is sized once, at the first rows, for ``room`` bytes of Message
    records (what the file's chunks decompress to: no more rows can come from them), and
    grows only for rows from elsewhere (messages outside chunks).  A paper replication's
    fields are ~130 MB: written into place they are written once, where pieces kept per chunk
    and joined at the end were written twice, and touching fresh memory is the larger part of
    a read's time.  The rows of the room left over are never touched, so never paged in."""

    def __init__(self, names: tuple[str, ...], room: int):
        self.names = names
        self.room = room
        self.rows: np.ndarray | None = None
        self.times = np.zeros(0, np.uint64)
        self.n = 0

    def add(self, rows: np.ndarray) -> None:
        """Copy ``rows``' fields (record or layout rows) after those added before."""
        if self.rows is None:
            self.rows = np.empty(0, selected_dtype(rows.dtype, self.names))
            self._reserve(min(self.room, _MEMORY) // rows.dtype.itemsize)
        end = self.n + len(rows)
        if end > len(self.rows):
            self._reserve(max(end, 2 * len(self.rows)))
        out = self.rows[self.n : end]
        for name in self.names:
            out[name] = rows[name]
        self.times[self.n : end] = rows["log_time"]
        self.n = end

    def _reserve(self, capacity: int) -> None:
        rows, times = np.empty(capacity, self.rows.dtype), np.empty(capacity, np.uint64)
        rows[: self.n], times[: self.n] = self.rows[: self.n], self.times[: self.n]
        self.rows, self.times = rows, times

    def result(self, layout: cdr.CdrLayout) -> tuple[np.ndarray, np.ndarray]:
        """The rows added (of ``layout``'s fields ``names`` when none was) and their times."""
        if self.rows is None:
            return np.empty(0, selected_dtype(layout.rows, self.names)), np.zeros(0, np.uint64)
        return self.rows[: self.n], self.times[: self.n]


def packed(blocks: list[np.ndarray], layout: cdr.CdrLayout) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``record_dtype(layout)``, block after block, as one array of the
    layout's packed rows (copied a run of fields at a time: cdr.copy_fields) and their log
    times."""
    total = sum(len(b) for b in blocks)
    rows = np.empty(total, layout.rows)
    times = np.empty(total, np.uint64)
    a = 0
    for block in blocks:
        cdr.copy_fields(rows[a : a + len(block)], block, layout)
        times[a : a + len(block)] = block["log_time"]
        a += len(block)
    return rows, times
