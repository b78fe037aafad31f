"""Walking an MCAP file's records front to back, by mcap's own ``Opcode``: the one walker
the reader (logging/reader.py) and the analysis's cheap look at a log's head both use, and the
check of a finished file's CRCs.

A record is an opcode byte, a u64 length and a body.  ``Records`` yields ``(opcode, body
start, end)`` over a buffer (an mmap of the file), and says afterwards why it stopped: a Data
End record followed by a whole summary and footer (the file is complete), or the end of what a
killed writer left (the file is not).  Nothing is decoded that the caller does not ask for.

Integrity (DESIGN.md): a finished file's Data End record holds the CRC of every byte before it
(magic, header, schemas, channels, metadata, chunks) and its footer the CRC of the summary, so
``verify_finished`` catches a changed byte anywhere, the metadata included, which has no check
of its own.  A file that was never finished has neither; each of its chunks has a CRC of its
own (the reader checks those), and its metadata cannot be checked at all.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.opcode import Opcode

from grounding.logging.errors import LogFormatError
from grounding.logging.mcap_layout import MAGIC, RECORD_PREFIX
from grounding.logging.writer import SCHEMA_RECORD

FOOTER_SIZE = RECORD_PREFIX + 20
DATA_END_SIZE = RECORD_PREFIX + 4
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
        self.ended = False  # the walk reached the end of the buffer (the file is cut short)

    def __iter__(self) -> Iterator[tuple[int, int, int]]:
        buf, n, p = self.buf, len(self.buf), self.start
        while True:
            if p + RECORD_PREFIX > n:
                self.why = f"ends without a Data End record ({n - p} stray bytes at the end)"
                self.ended = True
                return
            op, length = buf[p], _u64(buf, p + 1)[0]
            end = p + RECORD_PREFIX + length
            if end > n:
                self.why = f"its last record is cut off ({n - p} bytes ignored)"
                self.ended = True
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


@dataclass(frozen=True)
class Finish:
    """Where a finished file's integrity fields are, read from its footer."""

    data_end: int  # offset of the Data End record: the data section is everything before it
    data_crc: int  # 0: written without one
    summary_start: int
    summary_crc_end: int  # the summary CRC covers [summary_start, summary_crc_end)
    summary_crc: int


def finish(buf, path) -> Finish | None:
    """The footer's account of a finished file, or None where the file has no footer (never
    finished: the closing magic is the last thing a writer writes).  A footer that does not
    point at a Data End record is damage (bytes were added or removed): LogFormatError."""
    n = len(buf)
    footer = n - len(MAGIC) - FOOTER_SIZE
    if footer < len(MAGIC) or bytes(buf[n - len(MAGIC):]) != MAGIC or buf[footer] != Opcode.FOOTER:
        return None
    summary_start = _u64(buf, footer + RECORD_PREFIX)[0]
    data_end = (summary_start or footer) - DATA_END_SIZE
    if not len(MAGIC) <= data_end < footer or buf[data_end] != Opcode.DATA_END:
        raise LogFormatError(f"{path}: damaged log: its footer does not point at its Data End "
                             "record (bytes were added or removed; read it unchecked with "
                             "--no-verify)")
    return Finish(data_end, _u32(buf, data_end + RECORD_PREFIX)[0], summary_start or footer,
                  footer + RECORD_PREFIX + 16, _u32(buf, footer + RECORD_PREFIX + 16)[0])


def verify_finished(buf, path, end: Finish) -> None:
    """Check a finished file's data section and summary CRCs; LogFormatError naming the file
    if either does not match (a zero CRC is not checked, as MCAP says)."""
    if end.data_crc and zlib.crc32(buf[: end.data_end]) != end.data_crc:
        raise LogFormatError(f"{path}: damaged log: its data section (metadata, schemas and "
                             "chunks) does not match its CRC: a byte of it has changed (read it "
                             "unchecked with --no-verify)")
    if end.summary_crc and (zlib.crc32(buf[end.summary_start : end.summary_crc_end])
                            != end.summary_crc):
        raise LogFormatError(f"{path}: damaged log: its summary (statistics and index) does not "
                             "match its CRC (read it unchecked with --no-verify)")


def cut_before_metadata(path, why: str) -> LogFormatError:
    """The error for a log that a killed writer left before its metadata was written."""
    return LogFormatError(f"{path}: log was never finished ({why}) and was cut off before its "
                          "metadata: nothing in it can be read")


def head_metadata(path: str | Path, *, verify: bool = True) -> dict[str, dict[str, str]]:
    """The metadata records at the head of an MCAP file, those before its first message or
    chunk: where the writer puts them all (logging/container.py), so a log's config, lexicon
    and output map are read without decompressing a single chunk.  ``verify``: a finished
    file's CRCs are checked first (``verify_finished``: one pass over the file's bytes)."""
    path = Path(path)
    out: dict[str, dict[str, str]] = {}
    try:
        with open(path, "rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise LogFormatError(f"{path}: not an MCAP file")
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
                end = finish(mapped, path) if verify else None
                if end is not None:
                    with memoryview(mapped) as view:  # a slice of the map itself is a copy
                        verify_finished(view, path, end)
                records = Records(mapped)
                for op, body, stop in records:
                    if op in (Opcode.MESSAGE, Opcode.CHUNK) or stop > HEAD_LIMIT:
                        break
                    if op == Opcode.METADATA:
                        name, record = metadata(mapped, body)
                        out[name] = record
    except OSError as e:
        raise LogFormatError(f"cannot read {path}: {e.strerror}") from None
    except (struct.error, UnicodeDecodeError):
        raise LogFormatError(f"{path}: damaged MCAP file (its first records do not parse)"
                             ) from None
    if records.ended and SCHEMA_RECORD not in out:
        raise cut_before_metadata(path, records.why)
    return out
