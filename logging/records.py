"""Walking an MCAP file's records front to back, by mcap's own ``Opcode``: the one walker
the reader (logging/reader.py) and the analysis's cheap look at a log's head both use.

A record is an opcode byte, a u64 length and a body.  ``Records`` yields ``(opcode, body
start, end)`` over a buffer (an mmap of the file), and says afterwards why it stopped: a Data
End record followed by a whole summary and footer (the file is complete), or the end of what a
killed writer left (the file is not).  Nothing is decoded that the caller does not ask for.
"""

from __future__ import annotations

import mmap
import struct
from collections.abc import Iterator
from pathlib import Path

from mcap.opcode import Opcode

from grounding.logging.container import MAGIC, RECORD_PREFIX
from grounding.logging.errors import LogFormatError

FOOTER_SIZE = RECORD_PREFIX + 20
HEAD_LIMIT = 64 << 20  # bytes of records before the first chunk ``head_metadata`` reads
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
    """The records of a file's data section, in file order.

    After the iteration, ``complete`` says whether the file ended properly (a Data End record,
    then its summary and footer) and ``why`` says what was wrong where it did not.
    """

    def __init__(self, buf, start: int = len(MAGIC)):
        self.buf = buf
        self.start = start
        self.complete = False
        self.why = ""

    def __iter__(self) -> Iterator[tuple[int, int, int]]:
        buf, n, p = self.buf, len(self.buf), self.start
        while True:
            if p + RECORD_PREFIX > n:
                self.why = f"ends without a Data End record ({n - p} stray bytes at the end)"
                return
            op, length = buf[p], _u64(buf, p + 1)[0]
            end = p + RECORD_PREFIX + length
            if end > n:
                self.why = f"its last record is cut off ({n - p} bytes ignored)"
                return
            if op == 0:
                self.why = f"garbage from offset {p} ({n - p} bytes ignored)"
                return
            if op == Opcode.DATA_END:
                self.complete = (
                    n - end >= FOOTER_SIZE + len(MAGIC)
                    and bytes(buf[n - len(MAGIC) :]) == MAGIC
                    and buf[n - len(MAGIC) - FOOTER_SIZE] == Opcode.FOOTER
                )
                self.why = "" if self.complete else "its summary or footer is cut off"
                return
            if op == Opcode.FOOTER:
                self.why = "it has a footer but no Data End record"
                return
            yield op, p + RECORD_PREFIX, end
            p = end


def head_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The metadata records at the head of an MCAP file, those before its first message or
    chunk: where the writer puts them all (logging/container.py), so a log's config, lexicon
    and output map are read without decompressing a single chunk."""
    path = Path(path)
    out: dict[str, dict[str, str]] = {}
    try:
        with open(path, "rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise LogFormatError(f"{path}: not an MCAP file")
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
                for op, body, end in Records(mapped):
                    if op in (Opcode.MESSAGE, Opcode.CHUNK) or end > HEAD_LIMIT:
                        break
                    if op == Opcode.METADATA:
                        name, record = metadata(mapped, body)
                        out[name] = record
    except OSError as e:
        raise LogFormatError(f"cannot read {path}: {e.strerror}") from None
    except (struct.error, UnicodeDecodeError):
        raise LogFormatError(f"{path}: damaged MCAP file (its first records do not parse)"
                             ) from None
    return out
