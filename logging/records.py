"""Walking an MCAP file's records front to back, by mcap's own ``Opcode``: the one general
walker, which the reader (logging/reader.py), the lazy scans (logging/chunks.py) and the judge
of how a file ends (logging/integrity.py) use.

A record is an opcode byte, a u64 length and a body.  ``Records`` yields ``(opcode, body
start, end)`` over a buffer (an mmap of the file) up to the Data End record, and says
afterwards why it stopped: at a Data End (``complete``; ``stop`` is its offset), or at the end
of what a killed writer left.  Nothing is decoded that the caller does not ask for; whether
what follows a Data End makes the file finished, unfinished or damaged is integrity.py's.

``walk_chunk`` walks the records of one decompressed chunk however it is laid out: mixed
channels, Schema and Channel records among the messages, as any MCAP writer may leave them.
Our own writer's chunks hold one channel's records of one length each, which
logging/chunk_rows.py reads without a walk; this walk is for every other chunk (a foreign or a
damaged file's), and the reference that fast path is tested against.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator

import numpy as np
from mcap.opcode import Opcode

from grounding.logging.errors import LogFormatError
from grounding.logging.mcap_layout import MAGIC, RECORD_PREFIX

_u16 = struct.Struct("<H").unpack_from
_u32 = struct.Struct("<I").unpack_from
_u64 = struct.Struct("<Q").unpack_from
_RUN_WINDOW = 1024  # records in the first vectorised look-ahead of a run (a trial is ~100)
_RUN_HEAD = np.dtype({"names": ["opcode", "record_length", "channel_id"],
                      "formats": ["u1", "<u8", "<u2"], "offsets": [0, 1, RECORD_PREFIX],
                      "itemsize": RECORD_PREFIX + 2})


def string(buf, pos: int) -> tuple[str, int]:
    """An MCAP string at ``pos``: (text, position after it)."""
    n = _u32(buf, pos)[0]
    return bytes(buf[pos + 4 : pos + 4 + n]).decode("utf-8"), pos + 4 + n


def string_map(buf, pos: int) -> tuple[dict[str, str], int]:
    end = pos + 4 + _u32(buf, pos)[0]
    pos += 4
    out: dict[str, str] = {}
    while pos < end:
        key, pos = string(buf, pos)
        out[key], pos = string(buf, pos)
    return out, end


def metadata(buf, body: int) -> tuple[str, dict[str, str]]:
    """A Metadata record's name and its key-value map."""
    name, p = string(buf, body)
    return name, string_map(buf, p)[0]


class Records:
    """The records of a file's data section, in file order, up to its Data End record.

    After the iteration, ``complete`` says whether the walk reached a Data End record (at
    offset ``stop``), ``ended`` whether it ran into the end of the buffer (the file is cut
    short), and ``why`` what stopped it otherwise.  A Footer record met on the way is yielded
    like any other record: the caller decides what it means.
    """

    def __init__(self, buf, start: int = len(MAGIC)):
        self.buf = buf
        self.start = start
        self.complete = False
        self.stop = -1
        self.why = ""
        self.ended = False  # the walk reached the end of the buffer (the file is cut short)

    def __iter__(self) -> Iterator[tuple[int, int, int]]:
        buf, n, p = self.buf, len(self.buf), self.start
        while True:
            if p + RECORD_PREFIX > n:
                self.why = f"ends without a Data End record ({n - p} stray bytes at the end)"
                self.ended = True
                return
            op, length = buf[p], _u64(buf, p + 1)[0]
            if op == Opcode.DATA_END:
                self.complete, self.stop = True, p
                return
            end = p + RECORD_PREFIX + length
            if end > n:
                self.why = f"its last record is cut off ({n - p} bytes ignored)"
                self.ended = True
                return
            if op == 0:
                self.why = f"garbage from offset {p} ({n - p} bytes ignored)"
                return
            yield op, p + RECORD_PREFIX, end
            p = end


def walk_chunk(data, fixed: dict[int, int],
               other: Callable[[int, int, int], None]) -> dict[int, np.ndarray]:
    """The Message records of ``data`` (a decompressed chunk's records) on the channels of
    ``fixed`` (channel id: a Message record's body length on it), as the offsets of their
    records, by channel; every other record is handed to ``other(opcode, body, end)`` where
    it lies (a Channel record may add to ``fixed`` for the records after it).  Runs of one
    channel's records back to back are found vectorised, not record by record.  ValueError
    for a record cut short or a message of a ``fixed`` channel of another length."""
    n = len(data)
    runs: dict[int, list[np.ndarray]] = {}
    p = 0
    while p < n:
        if p + RECORD_PREFIX > n:
            raise ValueError("chunk ends inside a record header")
        op, length = data[p], _u64(data, p + 1)[0]
        end = p + RECORD_PREFIX + length
        if end > n:
            raise ValueError("record runs past the end of its chunk")
        channel = _u16(data, p + RECORD_PREFIX)[0] if op == Opcode.MESSAGE and length >= 2 \
            else -1
        if channel in fixed:
            if length != fixed[channel]:
                raise ValueError(f"a message of channel {channel} of {length} bytes, expected "
                                 f"{fixed[channel]} (another schema version?)")
            m = _run_length(data, p, channel, RECORD_PREFIX + length)
            size = RECORD_PREFIX + length
            runs.setdefault(channel, []).append(np.arange(p, p + m * size, size, np.int64))
            p += m * size
            continue
        other(op, p + RECORD_PREFIX, end)
        p = end
    return {c: np.concatenate(r) for c, r in runs.items()}


def _run_length(data, p: int, channel: int, size: int) -> int:
    """How many Message records of ``channel``, ``size`` bytes each, follow back to back
    from ``p`` (at least the one there)."""
    total = (len(data) - p) // size
    done, window = 0, _RUN_WINDOW
    while done < total:
        k = min(window, total - done)
        window = min(2 * window, 1 << 14)
        head = np.ndarray((k,), _RUN_HEAD, buffer=data, offset=p + done * size, strides=(size,))
        ok = ((head["opcode"] == Opcode.MESSAGE) & (head["record_length"] == size - RECORD_PREFIX)
              & (head["channel_id"] == channel))
        if not ok.all():
            return done + int(ok.argmin())
        done += k
    return done


def cut_before_metadata(path, why: str) -> LogFormatError:
    """The error for a log that a killed writer left before its metadata was written."""
    return LogFormatError(f"{path}: log was never finished ({why}) and was cut off before its "
                          "metadata: nothing in it can be read")
