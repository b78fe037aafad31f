"""Writing files so that they cannot half-happen, and never over something that exists.

Every output of the project goes through here (docs/ARCHITECTURE.md, "The folders"): it is written
to a
temporary name beside its target, flushed and fsynced, then moved into place in one step, so
a reader, a crash, a Ctrl-C or a full disk leaves either the whole file or none (the temporary
file is removed on the way out).  Moving into place never replaces a file unless the caller
says the file is its own state to update (a manifest going from running to complete):
``os.link`` refuses an existing name atomically, where a check before ``os.replace`` would
leave a window for a second writer.  Folders that a command creates (a run folder) are made
with one ``mkdir`` that fails if the folder exists, never a check and then a create.

Nothing planted beside a target can take a write: every file is created by ``create_new``
(``O_CREAT | O_EXCL | O_NOFOLLOW``), which fails on any existing name, a symbolic link (dangling
or not) included, and a temporary name carries random bits (``secrets``), so it cannot be
guessed and planted ahead.  A final name that is a symbolic link is refused, even for a file
the caller may replace.  The folders a target lies in are followed as they are: a symbolic link
among them (``runs/`` pointing at another disk) is the user's choice.  A temporary folder is
made by ``tempfile.mkdtemp``, private until it is renamed into place.  Nothing here creates a
missing parent folder, except where the caller asks for its own default location (``runs/``).

Every OS error is a ``WriteError`` naming the path and the reason ("No space left on
device", "Permission denied"): one line at the command line, never a traceback.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import shutil
import tempfile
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
    if Path(path).is_symlink():
        return FileExistsWriteError(f"refusing to write {path}: it is a symbolic link (to "
                                    f"{os.readlink(path)}), and nothing is written through one "
                                    "(remove it, or choose another name)")
    return FileExistsWriteError(f"refusing to overwrite {path}{f' ({what})' if what else ''}: "
                                "nothing that exists is ever overwritten (choose another name)")


_NEW = os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_WRONLY | os.O_CLOEXEC


def create_new(path: str | os.PathLike, mode: int = 0o644) -> int:
    """A file descriptor of a file just created at ``path``, which must not exist in any form:
    an existing file, folder or symbolic link (dangling or not) is a FileExistsError.  Every
    file the project writes is created here (a log in place, any other file under a temporary
    name)."""
    return os.open(path, _NEW, mode)


def _new_temporary(path: Path) -> tuple[Path, int]:
    """A temporary file created beside ``path``, under a name nobody can guess."""
    for _ in range(16):
        tmp = temp_name(path)
        try:
            return tmp, create_new(tmp)
        except FileExistsError:  # 64 random bits taken: only a planted name does that
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(path))


def check_new_file(path: str | os.PathLike, what: str = "") -> Path:
    """A path argument that a command will write a new file at, checked before any work: it
    must not exist, and its folder must.  Returns it as a Path."""
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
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
    """A temporary name beside ``path`` to write it under first: hidden, ending in ``.tmp``,
    with 64 random bits, so that no two writers share one and nobody can plant it ahead."""
    return path.with_name(f".{path.name}.{secrets.token_hex(8)}.tmp")


@contextlib.contextmanager
def new_file(path: str | os.PathLike, *, replace: bool = False) -> Iterator[BinaryIO]:
    """A binary file object whose contents appear at ``path`` only when the block ends
    without an error.  ``replace``: the file is the caller's own state and may exist."""
    path = Path(path)
    if path.is_symlink() or not replace and path.exists():
        raise refuse_existing(path)
    if not path.parent.is_dir():
        raise WriteError(f"cannot write {path}: its folder {path.parent} does not exist")
    try:
        tmp, fd = _new_temporary(path)
    except OSError as exc:
        raise WriteError(f"cannot write {path}: {why(exc)}") from None
    try:
        with open(fd, "wb") as f:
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
    if replace:  # over the caller's own state; a rename never follows a link at ``path``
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
        if os.path.lexists(path):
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


def make_folder(path: str | os.PathLike, what: str = "folder", *,
                exist_ok: bool = False) -> Path:
    """Create ``path``, whose parent must exist: one ``mkdir`` that fails if it exists (a
    folder the caller owns, ``exist_ok``: a folder that is there already is taken as it is)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise WriteError(f"cannot create {what} {path}: its folder {path.parent} does not "
                         "exist (create it first)")
    try:
        path.mkdir()
    except FileExistsError:
        if exist_ok and path.is_dir():
            return path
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
    if not path.parent.is_dir():
        raise WriteError(f"cannot create {what} {path}: its folder {path.parent} does not "
                         "exist (create it first)")
    return path


@contextlib.contextmanager
def new_folder(path: str | os.PathLike, what: str = "folder") -> Iterator[Path]:
    """A folder filled under a temporary name beside ``path`` and renamed into place when the
    block ends without an error (removed otherwise): a report appears whole or not at all.
    An OS error while it is filled (a full disk) is a WriteError naming ``path``."""
    path = check_new_folder(path, what)
    try:  # private (mode 0700) while it is filled: nothing can be planted in it
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    except OSError as exc:
        raise WriteError(f"cannot create {what} {path}: {why(exc)}") from None
    try:
        yield tmp
        tmp.chmod(0o777 & ~_umask())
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


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
