"""Walking an MCAP file's records front to back, by mcap's own ``Opcode``: the one walker
the reader (logging/reader.py), the lazy scans (logging/chunks.py) and the judge of how a file
ends (logging/integrity.py) use.

A record is an opcode byte, a u64 length and a body.  ``Records`` yields ``(opcode, body
start, end)`` over a buffer (an mmap of the file) up to the Data End record, and says
afterwards why it stopped: at a Data End (``complete``; ``stop`` is its offset), or at the end
of what a killed writer left.  Nothing is decoded that the caller does not ask for; whether
what follows a Data End makes the file finished, unfinished or damaged is integrity.py's.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

from mcap.opcode import Opcode

from grounding.logging.errors import LogFormatError
from grounding.logging.mcap_layout import MAGIC, RECORD_PREFIX

_u32 = struct.Struct("<I").unpack_from
_u64 = struct.Struct("<Q").unpack_from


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


def cut_before_metadata(path, why: str) -> LogFormatError:
    """The error for a log that a killed writer left before its metadata was written."""
    return LogFormatError(f"{path}: log was never finished ({why}) and was cut off before its "
                          "metadata: nothing in it can be read")
