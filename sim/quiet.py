"""Silencing what pybullet's C++ side prints on the process's own file descriptors.

pybullet writes its build time on stderr at import; a CLI's stderr is for errors and its stdout
is its output (``grounding demo --json``), so either can be closed around such a call.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

_LIBC = ctypes.CDLL(None)


@contextmanager
def quiet(*fds: int) -> Iterator[None]:
    # Python's own buffered output goes out first, and C's buffered output (stdout is fully
    # buffered when it is a pipe) is flushed into the void before the descriptors come back.
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()
    _LIBC.fflush(None)
    saved = []
    try:
        for fd in fds:
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:  # no such descriptor: nothing to silence
                continue
        with open(os.devnull, "w") as null:
            for fd, _ in saved:
                os.dup2(null.fileno(), fd)
            try:
                yield
            finally:
                _LIBC.fflush(None)
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
