"""Writing files so that they cannot half-happen, and never over something that exists.

Every output of the project goes through here (DESIGN.md, "Data contract"): it is written to a
temporary name beside its target, flushed and fsynced, then moved into place in one step, so
a reader, a crash, a Ctrl-C or a full disk leaves either the whole file or none (the temporary
file is removed on the way out).  Moving into place never replaces a file unless the caller
says the file is its own state to update (a manifest going from running to complete):
``os.link`` refuses an existing name atomically, where a check before ``os.replace`` would
leave a window for a second writer.  Folders that a command creates (a run folder) are made
with one ``mkdir`` that fails if the folder exists, never a check and then a create.

Every OS error is a ``WriteError`` naming the path and the reason ("No space left on
device", "Permission denied"): one line at the command line, never a traceback.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from .errors import GroundingError


class WriteError(GroundingError):
    """A file or folder that cannot be written: it exists, its folder is missing, the disk is
    full, permission is denied...; the message names the path."""


class FileExistsWriteError(WriteError):
    """The target exists, and nothing that exists is overwritten."""


def why(exc: OSError) -> str:
    """The reason of an OS error, as the OS words it."""
    return exc.strerror or str(exc) or type(exc).__name__


def refuse_existing(path: Path, what: str = "") -> FileExistsWriteError:
    return FileExistsWriteError(f"refusing to overwrite {path}{f' ({what})' if what else ''}: "
                                "nothing that exists is ever overwritten (choose another name)")


def check_new_file(path: str | os.PathLike, what: str = "") -> Path:
    """A path argument that a command will write a new file at, checked before any work: it
    must not exist, and its folder must.  Returns it as a Path."""
    path = Path(path)
    if path.is_dir():
        raise WriteError(f"{path} is a folder, not a file name")
    if path.exists() or path.is_symlink():
        raise refuse_existing(path, what)
    parent = path.parent
    if not parent.is_dir():
        raise WriteError(f"{path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise WriteError(f"{path}: cannot write into folder {parent} (Permission denied)")
    return path


def temp_name(path: Path) -> Path:
    """The temporary name beside ``path`` that it is written under first (hidden, and unique
    per process so that two writers never share one)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def new_file(path: str | os.PathLike, *, replace: bool = False) -> Iterator[BinaryIO]:
    """A binary file object whose contents appear at ``path`` only when the block ends
    without an error.  ``replace``: the file is the caller's own state and may exist."""
    path = Path(path)
    if not replace and (path.exists() or path.is_symlink()):
        raise refuse_existing(path)
    tmp = temp_name(path)
    try:
        f = open(tmp, "wb")  # noqa: SIM115  (our pid's name: only a killed twin left one)
    except OSError as exc:
        raise WriteError(f"cannot write {path}: {why(exc)}") from None
    try:
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        publish(tmp, path, replace=replace)
    except OSError as exc:
        _discard(tmp)
        raise WriteError(f"cannot write {path}: {why(exc)}") from None
    except BaseException:
        _discard(tmp)
        raise


def _discard(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        tmp.unlink()


def publish(tmp: Path, path: Path, *, replace: bool = False) -> Path:
    """Move the finished temporary file ``tmp`` to ``path`` in one step; without ``replace``
    an existing ``path`` is refused (and ``tmp`` removed)."""
    if replace:
        os.replace(tmp, path)
        return path
    try:
        os.link(tmp, path)  # fails, atomically, if path exists
    except FileExistsError:
        _discard(tmp)
        raise refuse_existing(path) from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
            raise
        # a file system without hard links: the next best thing, a check just before
        if path.exists():
            _discard(tmp)
            raise refuse_existing(path) from None
        os.replace(tmp, path)
        return path
    tmp.unlink()
    return path


def write_bytes(path: str | os.PathLike, data: bytes, *, replace: bool = False) -> Path:
    with new_file(path, replace=replace) as f:
        f.write(data)
    return Path(path)


def write_text(path: str | os.PathLike, text: str, *, replace: bool = False) -> Path:
    return write_bytes(path, text.encode("utf-8"), replace=replace)


def write_with(path: str | os.PathLike, write: Callable[[BinaryIO], object], *,
               replace: bool = False) -> Path:
    """``write(f)`` fills the file (numpy's savez, a parquet writer...), atomically."""
    with new_file(path, replace=replace) as f:
        write(f)
    return Path(path)


def make_parents(path: Path) -> Path:
    """``path`` after creating the folders it is to be written in."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WriteError(f"cannot write {path}: cannot create its folder {path.parent} "
                         f"({why(exc)})") from None
    return path


def make_folder(path: str | os.PathLike, what: str = "folder") -> Path:
    """Create ``path`` (and its missing parents): one ``mkdir`` that fails if it exists."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.mkdir()
    except FileExistsError:
        raise FileExistsWriteError(f"{path} already exists; a {what} is never overwritten "
                                   "(choose another name)") from None
    except OSError as exc:
        raise WriteError(f"cannot create {what} {path}: {why(exc)}") from None
    return path


def check_new_folder(path: str | os.PathLike, what: str = "folder") -> Path:
    """A folder a command will create (and its missing parents), checked before any work:
    it must not exist."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        raise FileExistsWriteError(f"{path} already exists; a {what} is never overwritten "
                                   "(remove it, or choose another name)")
    return path


@contextlib.contextmanager
def new_folder(path: str | os.PathLike, what: str = "folder") -> Iterator[Path]:
    """A folder filled under a temporary name beside ``path`` and renamed into place when the
    block ends without an error (removed otherwise): a report appears whole or not at all.
    An OS error while it is filled (a full disk) is a WriteError naming ``path``."""
    path = check_new_folder(path, what)
    tmp = temp_name(path)
    shutil.rmtree(tmp, ignore_errors=True)  # left by a killed process with our pid
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()
    except OSError as exc:
        raise WriteError(f"cannot create {what} {path}: {why(exc)}") from None
    try:
        yield tmp
        os.rename(tmp, path)  # refuses a non-empty folder that appeared meanwhile
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if exc.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR):
            raise FileExistsWriteError(f"{path} appeared while the {what} was written; "
                                       "nothing that exists is overwritten") from None
        raise WriteError(f"cannot write {what} {path}: {why(exc)}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
