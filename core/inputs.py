"""Reading what the user names as input (a config, a lexicon, a script, a checkpoint, a run's
JSON files, a log) without hanging or filling memory on something that is not a file.

``/dev/zero`` would be read until memory runs out, ``/dev/urandom`` too, and a FIFO with no
writer blocks its reader's ``open`` for good.  So an input is opened without blocking, must be
a regular file (anything else is refused in one line that says what it is), and is read up to
a size limit fit for its kind.  Standard input (``--script -``) is the one stream the user may
hand over, and is read up to the same limit.  Text must be UTF-8 and free of control
characters other than tabs and line ends: random bytes are "not a text file", wherever they
come from, rather than control codes echoed to a terminal.
"""

from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path
from typing import BinaryIO

from .errors import GroundingError

TEXT_LIMIT = 16 << 20  # a config, a lexicon, a script, a run's JSON file
_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))
# control characters a text may not hold: all of C0 but tab, line feed and carriage return,
# and DEL (form feed and vertical tab are line ends to str.splitlines, and allowed too)
_CONTROL = {c for c in range(32) if c not in (9, 10, 11, 12, 13)} | {127}


class InputError(GroundingError):
    """An input that cannot be read: missing, not a regular file, too large, not text."""


def _named(what: str, where: object) -> str:
    return f"{what} {where}" if what else str(where)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def open_regular(path: str | os.PathLike, what: str) -> int:
    """A file descriptor of ``path``, which must be a regular file (after following links);
    InputError (``cannot read <what> <path>: ...``) otherwise.  The open never blocks: a FIFO
    is refused, not waited on."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as e:
        raise InputError(f"cannot read {_named(what, path)}: {e.strerror or e}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise InputError(f"cannot read {_named(what, path)}: it is {_kind(mode)}, not a "
                         "regular file")
    os.set_blocking(fd, True)
    return fd


@contextlib.contextmanager
def open_input(path: str | os.PathLike, what: str):
    """``open_regular`` as a binary file object, closed at the end of the block."""
    with open(open_regular(path, what), "rb") as f:
        yield f


def _read_limited(f: BinaryIO, where: str, what: str, limit: int) -> bytes:
    data = f.read(limit + 1)
    if len(data) > limit:
        raise InputError(f"{_named(what, where)} is larger than {limit >> 20} MiB, more than "
                         "this input can be")
    return data


def read_bytes(path: str | os.PathLike, what: str, limit: int = TEXT_LIMIT) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (InputError otherwise)."""
    with open_input(path, what) as f:
        try:
            size = os.fstat(f.fileno()).st_size
            if size > limit:
                raise InputError(f"{_named(what, path)} is larger than {limit >> 20} MiB, "
                                 "more than this input can be")
            return _read_limited(f, str(path), what, limit)
        except OSError as e:
            raise InputError(f"cannot read {_named(what, path)}: {e.strerror or e}") from None


def as_text(data: bytes, where: str, what: str, *, plain: bool = False) -> str:
    """``data`` as UTF-8 text, or InputError (``<what> <where> is not UTF-8 text``);
    ``plain``: control characters are refused too (``not a text file``)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        if plain:
            raise InputError(f"{_named(what, where)} is not a text file (byte {e.start} is "
                             "not UTF-8)") from None
        raise InputError(f"{_named(what, where)} is not UTF-8 text (byte {e.start})") from None
    if plain:
        bad = next((i for i, c in enumerate(data) if c in _CONTROL), None)
        if bad is not None:
            line = data.count(b"\n", 0, bad) + 1
            raise InputError(f"{_named(what, where)} is not a text file (control character "
                             f"0x{data[bad]:02x} on line {line})")
    return text


def read_text(path: str | os.PathLike, what: str, limit: int = TEXT_LIMIT, *,
              plain: bool = False) -> str:
    """A regular file of UTF-8 text (``as_text``)."""
    return as_text(read_bytes(path, what, limit), str(path), what, plain=plain)


def read_stream(f: BinaryIO, where: str, what: str, limit: int = TEXT_LIMIT, *,
                plain: bool = False) -> str:
    """Text from a stream the user hands over (standard input), up to ``limit`` bytes."""
    try:
        data = _read_limited(f, where, what, limit)
    except OSError as e:
        raise InputError(f"cannot read {_named(what, where)}: {e.strerror or e}") from None
    return as_text(data, where, what, plain=plain)


def is_regular(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a regular file (following links), without opening it."""
    try:
        return stat.S_ISREG(Path(path).stat().st_mode)
    except OSError:
        return False
