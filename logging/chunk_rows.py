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
fields, only those (``selected`` per chunk, ``joined`` at the end).
"""

from __future__ import annotations

import functools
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


def selected(rows: np.ndarray, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(the fields ``names`` of ``rows`` packed, their log times), copied: a reader that needs a
    few fields keeps those and lets the decompressed chunk go at once (a paper replication's
    steps are 300 MB whole, a third of that in the fields a report reads)."""
    out = np.empty(len(rows), selected_dtype(rows.dtype, names))
    for name in names:
        out[name] = rows[name]
    return out, np.array(rows["log_time"], np.uint64)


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


def joined(parts: list[tuple[np.ndarray, np.ndarray]], layout: cdr.CdrLayout,
           fields: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``selected``'s pieces as one array of the fields and one of log times."""
    if not parts:
        return np.empty(0, selected_dtype(layout.rows, fields)), np.zeros(0, np.uint64)
    return (np.concatenate([rows for rows, _ in parts]),
            np.concatenate([times for _, times in parts]))
