"""One writer per folder: an advisory lock that a run or a sweep takes on its folder before it
touches a file in it, and holds until its last word is written.

The lock is ``fcntl.flock`` on a hidden file in the folder (``LOCK_NAME``).  The kernel holds
it, not the file: it goes when the holder's process ends, however it ends (SIGKILL and power
loss included), so a lock left by a killed process is simply taken by the next one.  The
holder's PID is written into the file only for the message a second process gets ("in use by
PID 1234").  A holder that ends properly removes the file while it still holds the lock, and a
process that locked a file since removed tries again, so two processes can never both believe
they hold the folder.

A run's worker processes write into the folder while their parent holds its lock (they die
with it: experiment/engines.py).  A log being written is also locked on its own
(logging/container.py), so that nothing that clears a folder can delete a log a live process
is writing (``remove_unless_held``).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from .errors import GroundingError
from .files import WriteError, why

LOCK_NAME = ".grounding.lock"


class FolderInUseError(GroundingError):
    """Another live process holds the folder's lock."""


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        text = ""
    return f"PID {text}" if text.isdigit() else "a process whose PID it did not record"


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, what: str) -> Iterator[Path]:
    """Hold ``folder``'s lock for the block; FolderInUseError (one line naming the holder's
    PID) if another process holds it.  ``what`` names the folder in that line ("run",
    "sweep")."""
    path = Path(folder) / LOCK_NAME
    fd = _acquire(path, what)
    try:
        yield path
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)  # still held: whoever opens it next sees it gone and retries
        os.close(fd)


def _acquire(path: Path, what: str) -> int:
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise WriteError(f"cannot lock {path.parent} (its lock file {path.name}: "
                             f"{why(exc)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise FolderInUseError(
                f"{path.parent} is in use: another grounding process ({holder}) is writing "
                f"this {what}; wait for it to end (or stop it), or choose another --out"
            ) from None
        except OSError as exc:
            os.close(fd)
            raise WriteError(f"cannot lock {path.parent}: {why(exc)}") from None
        try:
            same = os.stat(path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the holder removed it as we locked it: lock the new one
    with contextlib.suppress(OSError):  # only for the message: a full disk may refuse it
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def lock_file(fd: int) -> None:
    """Lock a file this process has just created and goes on writing (a log), for as long as
    it keeps ``fd`` open."""
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


def remove_unless_held(path: str | os.PathLike) -> bool:
    """Remove ``path`` unless a live process holds it locked (``lock_file``: it is being
    written); False if one does, and then it is left alone.  A missing file is fine."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK)
    except FileNotFoundError:
        return True
    except OSError:  # a symbolic link, say: not a file anybody writes through
        Path(path).unlink(missing_ok=True)
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return False
    try:
        Path(path).unlink(missing_ok=True)  # while locked: nobody takes it meanwhile
    finally:
        os.close(fd)
    return True
