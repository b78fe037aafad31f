"""How a log ends, and whether its bytes check: the one judge of finished, unfinished and
damaged that every reader asks (``read_log``, the lazy scans' ``LogChunks``, the analysis's
look at a log's head).

A log ends where its Data End record says.  A finished file is: data section, Data End (the
CRC of every byte before it), summary, footer (the CRC of the summary), closing magic, and
nothing after.  A writer that was killed leaves a prefix of that:

- no Data End at all: the log is **unfinished**; it is read up to its last complete chunk, and
  each chunk's own CRC is all that can be checked (its metadata cannot be);
- a Data End but its summary, footer or closing magic cut off: **unfinished** too, but its data
  section CRC is there and is checked, metadata included.

Anything else is **damaged**, never unfinished: bytes after the closing magic, a Data End of
the wrong length, a footer that does not point at the Data End, a footer before any Data End,
a file that ends with the closing magic but no footer before it, a CRC that does not match,
or a zero CRC in a log whose header names this project's writer (which always writes them).
A damaged log is a LogFormatError naming the file; ``verify=False`` (``--no-verify``) reads
it anyway as far as it parses, and says why it is damaged instead of calling it unfinished.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from mcap.opcode import Opcode

from grounding.core import inputs
from grounding.logging.errors import LogFormatError
from grounding.logging.log_names import SCHEMA_RECORD
from grounding.logging.mcap_layout import MAGIC, RECORD_PREFIX
from grounding.logging.records import Records, cut_before_metadata, metadata, string

FOOTER_SIZE = RECORD_PREFIX + 20
DATA_END_SIZE = RECORD_PREFIX + 4
OUR_LIBRARY = "grounding-transfer"  # the Header's library of this project's writer
_u32 = struct.Struct("<I").unpack_from
_u64 = struct.Struct("<Q").unpack_from
_UNCHECKED = " (read it unchecked with --no-verify)"


@dataclass(frozen=True)
class Ending:
    """How one file ends.  ``complete``: it was finished; ``why``: why not (empty if it
    was); ``damage``: what is wrong with its end (only with ``verify=False``, which does not
    raise it); ``data_end``: the offset of its Data End record (-1: none), whose ``data_crc``
    covers every byte before it; the summary CRC covers ``[summary_start, summary_crc_end)``
    (complete files only)."""

    complete: bool
    why: str = ""
    damage: str = ""
    data_end: int = -1
    data_crc: int = 0
    summary_start: int = 0
    summary_crc_end: int = 0
    summary_crc: int = 0


def _damaged(path, what: str) -> LogFormatError:
    return LogFormatError(f"{path}: damaged log: {what}{_UNCHECKED}")


def ending(buf, path, *, verify: bool = True) -> Ending:
    """How ``buf`` (a whole file, mapped) ends; LogFormatError if its end is damaged, unless
    ``verify`` is off (then the damage is in ``Ending.damage``).  Its CRCs are not checked
    here (``check``)."""
    try:
        return _ending(buf, path)
    except _Damage as d:
        if verify:
            raise _damaged(path, str(d)) from None
        return Ending(False, why=f"its end is damaged: {d}", damage=str(d))


class _Damage(Exception):
    pass


def _ending(buf, path) -> Ending:
    n = len(buf)
    footer = n - len(MAGIC) - FOOTER_SIZE
    closed = n >= len(MAGIC) and bytes(buf[n - len(MAGIC):]) == MAGIC
    if closed and footer >= len(MAGIC) and buf[footer] == Opcode.FOOTER:
        summary_start = _u64(buf, footer + RECORD_PREFIX)[0]
        data_end = (summary_start or footer) - DATA_END_SIZE
        if not len(MAGIC) <= data_end < footer or buf[data_end] != Opcode.DATA_END:
            raise _Damage("its footer does not point at its Data End record (bytes were added "
                          "or removed)")
        _check_data_end(buf, data_end)
        return Ending(True, data_end=data_end, data_crc=_u32(buf, data_end + RECORD_PREFIX)[0],
                      summary_start=summary_start or footer,
                      summary_crc_end=footer + RECORD_PREFIX + 16,
                      summary_crc=_u32(buf, footer + RECORD_PREFIX + 16)[0])
    # no footer at the end: walk to the Data End, if there is one
    records = Records(buf)
    for op, _, _ in records:
        if op == Opcode.FOOTER:
            raise _Damage("it has a footer before any Data End record")
    if not records.complete:  # the walk stopped without reaching a Data End
        if closed:
            raise _Damage("it ends with MCAP's closing magic, but its records do not reach a "
                          f"Data End record ({records.why})")
        return Ending(False, why=records.why)
    data_end = records.stop
    _check_data_end(buf, data_end)
    why = _after_data_end(buf, data_end + DATA_END_SIZE, closed)
    return Ending(False, why=why, data_end=data_end,
                  data_crc=_u32(buf, data_end + RECORD_PREFIX)[0])


def _check_data_end(buf, at: int) -> None:
    length = _u64(buf, at + 1)[0] if at + RECORD_PREFIX <= len(buf) else None
    if length != DATA_END_SIZE - RECORD_PREFIX:
        raise _Damage(f"its Data End record says it is {length} bytes long, not 4")


def _after_data_end(buf, p: int, closed: bool) -> str:
    """Why a file whose Data End ends at ``p`` is unfinished (its summary or footer was cut
    off), or _Damage where what follows it cannot be a cut-off summary: bytes after a footer
    and its closing magic, or (``closed``: the file ends with the magic) no footer at all."""
    n = len(buf)
    while p + RECORD_PREFIX <= n:
        op, length = buf[p], _u64(buf, p + 1)[0]
        end = p + RECORD_PREFIX + length
        if op == Opcode.FOOTER:
            if length != FOOTER_SIZE - RECORD_PREFIX:
                raise _Damage(f"its footer record says it is {length} bytes long, not 20")
            rest = bytes(buf[end:n]) if end <= n else b""
            if rest.startswith(MAGIC):
                raise _Damage(f"{len(rest) - len(MAGIC)} bytes follow its end")
            if end <= n and not MAGIC.startswith(rest) or closed:
                raise _Damage(f"{len(rest)} bytes that are not MCAP's closing magic follow its "
                              "footer")
            return "its closing magic is cut off"
        if end > n or op == 0:
            break
        p = end
    if closed:
        raise _Damage("it ends with MCAP's closing magic, but with no footer before it")
    return "its summary or footer is cut off (its Data End was written)"


def _our_writer(buf) -> bool:
    """Whether the file's Header names this project's writer."""
    try:
        at = len(MAGIC)
        if buf[at] != Opcode.HEADER:
            return False
        _, p = string(buf, at + RECORD_PREFIX)  # the profile
        library, _ = string(buf, p)
    except (struct.error, IndexError, UnicodeDecodeError):
        return False
    return library.startswith(OUR_LIBRARY)


def check(buf, path, end: Ending) -> None:
    """Check the file's data section CRC (where it has a Data End) and summary CRC (where it
    is complete); LogFormatError naming the file if either does not match, or is zero in a log
    of this project's writer.  A zero CRC of another writer is not checked, as MCAP says."""
    ours = _our_writer(buf)
    if end.data_end >= 0:
        if end.data_crc == 0 and ours:
            raise _damaged(path, "its Data End holds no CRC, which this project's writer "
                                 "always writes")
        if end.data_crc and zlib.crc32(buf[: end.data_end]) != end.data_crc:
            raise _damaged(path, "its data section (metadata, schemas and chunks) does not "
                                 "match its CRC: a byte of it has changed")
    if end.complete:
        if end.summary_crc == 0 and ours:
            raise _damaged(path, "its footer holds no summary CRC, which this project's "
                                 "writer always writes")
        if end.summary_crc and (zlib.crc32(buf[end.summary_start : end.summary_crc_end])
                                != end.summary_crc):
            raise _damaged(path, "its summary (statistics and index) does not match its CRC")


def checked_ending(buf, path, *, verify: bool = True) -> Ending:
    """``ending``, then (``verify``) ``check``."""
    end = ending(buf, path, verify=verify)
    if verify:
        check(buf, path, end)
    return end


@dataclass(frozen=True)
class Head:
    """What a look at a log without decompressing it gives: its metadata, how it ends."""

    metadata: dict[str, dict[str, str]]
    ending: Ending


def log_head(path: str | Path, *, verify: bool = True) -> Head:
    """The metadata records of an MCAP file, those outside its chunks (where MCAP keeps them;
    this project's writer puts them all before the first chunk: logging/container.py), read
    without decompressing a chunk, and how the file ends (``ending``).  ``verify``: its end's
    damage is raised and its CRCs checked first (one pass over the file's bytes)."""
    path = Path(path)
    out: dict[str, dict[str, str]] = {}
    try:
        fd = inputs.open_regular(path, "log")
    except inputs.InputError as e:
        raise LogFormatError(str(e)) from None
    try:
        with open(fd, "rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise LogFormatError(f"{path}: not an MCAP file")
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
                with memoryview(mapped) as view:  # a slice of the map itself is a copy
                    end = checked_ending(view, path, verify=verify)
                records = Records(mapped)
                for op, body, _ in records:
                    if op == Opcode.METADATA:
                        name, record = metadata(mapped, body)
                        out[name] = record
    except OSError as e:
        raise LogFormatError(f"cannot read {path}: {e.strerror}") from None
    except (struct.error, UnicodeDecodeError):
        raise LogFormatError(f"{path}: damaged MCAP file (its records do not parse)") from None
    if records.ended and SCHEMA_RECORD not in out:
        raise cut_before_metadata(path, records.why)
    return Head(out, end)
