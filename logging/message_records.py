"""A block's MCAP Message records, built in one compiled pass over its rows.

Built with numpy, a block's records take a structured array, a field assignment each for the
record header's six fields, a CDR array with its own copies (cdr.encode) and the payload copy:
about a dozen whole-array operations, each costly on the cold caches that a physics step
leaves, and over a replication's blocks (and its trial records, one each) that was most of
what the step log cost.  One pass over the rows writes the same bytes at a fraction of it:
tests/test_log_records.py holds them
against the numpy reference (``cdr.encode`` and ``mcap_layout.message_record_dtype``).
A batch of several channels' blocks (``Part``) is one block of records in log-time order
(``file_order``, ``pack_at``), and a chunk's Message Index records are built from the
records' offsets (``message_index``): tests/test_step_batch.py holds the file against one
call per block.

A payload is ``prefix`` (the CDR encapsulation header) then byte runs of its source row,
``spans`` (source offset, payload offset, bytes); whatever no run covers is zero (CDR's
padding).  A source row that already is the payload is one run of its whole width.
"""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass

import numba
import numpy as np
from mcap.opcode import Opcode

from grounding.logging.cdr import Gather
from grounding.logging.mcap_layout import MESSAGE_HEADER, RECORD_PREFIX, message_record_dtype

# Not nogil: the kernel takes a µs, and a thread that lets go of the GIL waits to get it back
# while the chunk thread runs Python (measured: a trial record's wall time doubled).
jit = numba.njit(cache=True)



def _field(name: str) -> tuple[int, int]:
    """Where mcap_layout puts a field of the record header, and its width."""
    dtype, offset = message_record_dtype(0).fields[name][:2]
    return offset, dtype.itemsize


_LENGTH, _LENGTH_BYTES = _field("record_length")
_CHANNEL, _CHANNEL_BYTES = _field("channel_id")
_SEQUENCE, _SEQUENCE_BYTES = _field("sequence")
_LOG_TIME, _TIME_BYTES = _field("log_time")
_PUBLISH_TIME, _ = _field("publish_time")
_U8 = np.uint64(8)
_BYTE = np.uint64(0xFF)


@jit
def _put(record, offset, value, nbytes) -> None:
    """``value`` little endian into ``nbytes`` bytes of ``record`` from ``offset``."""
    v = np.uint64(value)
    for k in range(nbytes):
        record[offset + k] = np.uint8((v >> (_U8 * np.uint64(k))) & _BYTE)


@jit
def _record(record, opcode, length, channel_id, sequence, log_time, row, spans, prefix) -> None:
    """One Message record into ``record`` (zeroed): the header's fields, then the payload."""
    record[0] = opcode
    _put(record, _LENGTH, length, _LENGTH_BYTES)
    _put(record, _CHANNEL, channel_id, _CHANNEL_BYTES)
    _put(record, _SEQUENCE, sequence, _SEQUENCE_BYTES)
    _put(record, _LOG_TIME, log_time, _TIME_BYTES)
    _put(record, _PUBLISH_TIME, log_time, _TIME_BYTES)
    for k in range(prefix.size):
        record[MESSAGE_HEADER + k] = prefix[k]
    for s in range(spans.shape[0]):
        src = np.uint64(spans[s, 0])
        dst = np.uint64(MESSAGE_HEADER + spans[s, 1])
        for k in range(np.uint64(spans[s, 2])):
            record[dst + k] = row[src + k]


@jit
def pack_at(out, offsets, size, opcode, channel_id, first_sequence, log_time, source, spans,
            prefix) -> None:
    """Record ``i`` (``size`` bytes) of the flat, zeroed buffer ``out``, from
    ``out[offsets[i]]`` on, becomes the Message record of ``source`` row ``i``, logged and
    published at ``log_time[i]``, with sequence number ``first_sequence + i`` (mod 2**32, as
    MCAP's field is 32 bits).  Offsets in row order pack one channel's block; offsets from
    ``file_order`` interleave a batch's channels.  Indices are unsigned so that numba need
    not handle negative ones: the byte loops then compile to vector copies (ten times
    faster)."""
    length = size - RECORD_PREFIX
    for i in range(offsets.size):
        start = np.uint64(offsets[i])
        _record(out[start:start + np.uint64(size)], opcode, length, channel_id,
                (first_sequence + i) & 0xFFFFFFFF, log_time[i], source[i], spans, prefix)


def file_order(times: list[np.ndarray], sizes: list[int]) -> tuple[list[np.ndarray], int]:
    """Where each message of several channels' blocks goes in one block of records: in log
    time order, and at equal times in the order the blocks are given (a trial after the
    steps it ended with, as when each was written by a call of its own).  Returns each
    block's record offsets (uint64) and the bytes of them all."""
    order = np.argsort(np.concatenate(times), kind="stable")
    size = np.repeat(np.array(sizes, np.uint64), [len(t) for t in times])[order]
    offsets = np.empty(len(order), np.uint64)
    offsets[order] = np.cumsum(size) - size
    bounds = np.cumsum([0] + [len(t) for t in times])
    return [offsets[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)], int(size.sum())


@jit
def goes_back(times, last) -> bool:
    """Whether integer ``times`` start before ``last`` (of their dtype) or ever decrease: the
    writer's check, in one pass rather than numpy's four operations."""
    prev = last
    for i in range(times.size):
        if times[i] < prev:
            return True
        prev = times[i]
    return False


@dataclass(frozen=True)
class Part:
    """One channel's share of a block of messages (``McapContainer.add_parts``): payload
    rows ``(n, size)`` uint8, or rows of one dtype that ``gather`` assembles payloads from."""

    channel_id: int
    rows: np.ndarray
    log_time: np.ndarray  # uint64 ns, one per row
    gather: Gather | None = None


def message_index(channel_id: int, blocks: list[tuple[np.ndarray, np.ndarray]]) -> bytes:
    """A chunk's Message Index record of one channel: each message's log time and offset in
    the chunk's records, from its blocks' (log times, offsets)."""
    pairs = np.empty((sum(len(t) for t, _ in blocks), 2), dtype="<u8")
    pairs[:, 0] = np.concatenate([t for t, _ in blocks])
    pairs[:, 1] = np.concatenate([offsets for _, offsets in blocks])
    body = pairs.tobytes()
    return struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(body), channel_id,
                       len(body)) + body


@functools.lru_cache(maxsize=64)
def whole(size: int) -> Gather:
    """The source row is the payload."""
    return Gather(size, np.zeros(0, np.uint8), np.array([[0, 0, size]], np.int64))


def records(gather: Gather, opcode: int, channel_id: int, first_sequence: int,
            log_time: np.ndarray, source: np.ndarray) -> np.ndarray:
    """``(n, MESSAGE_HEADER + gather.size)`` uint8: the Message records of ``source``'s rows,
    one channel's block in row order."""
    rows = as_bytes(source)
    size = MESSAGE_HEADER + gather.size
    out = np.zeros((len(rows), size), np.uint8)
    pack_at(out.reshape(-1), np.arange(len(rows), dtype=np.uint64) * np.uint64(size), size,
            opcode, channel_id, first_sequence, log_time, rows, gather.spans, gather.prefix)
    return out


def as_bytes(rows: np.ndarray) -> np.ndarray:
    """Rows of any fixed-size dtype as ``(n, itemsize)`` uint8, the kernel's source."""
    rows = np.ascontiguousarray(rows)
    return rows.view(np.uint8).reshape(len(rows), -1)
