"""The rerun viewer: finding it, opening a replay in it, and the live view's targets.

A live view's target is checked before any training starts (``check_target``): a viewer to
connect to must answer one TCP connect within a few seconds, because rerun's own client,
given an address where nothing listens, retries in the background for the whole run (which
it slowed tenfold here) and the run still ends as if all was well; a file to save to must not
exist.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path
from urllib.parse import urlsplit

import rerun as rr

from grounding.core import files
from grounding.logging.errors import ViewerError

MODES = ("spawn", "connect", "save")
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"  # what rerun connects to by default
CONNECT_TIMEOUT_S = 3.0


def find_viewer() -> str:
    """Path of the ``rerun`` viewer executable, or ViewerError (one line) where none can run:
    not installed, or (on Linux) no display to open a window on."""
    import shutil
    import sys

    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ViewerError(
            "no display to open the rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset)"
        )
    beside = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise ViewerError("the rerun viewer is not installed (no 'rerun' executable found)")
    return found


def open_in_viewer(path: str | os.PathLike) -> None:
    """Open an .rrd in a new, detached rerun viewer (ViewerError where none can run)."""
    import subprocess

    viewer = find_viewer()
    try:
        subprocess.Popen(
            [viewer, str(path)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as exc:
        raise ViewerError(f"could not start the rerun viewer {viewer}: {exc}") from None


def parse_target(target: str) -> tuple[str, str | None]:
    """``spawn`` | ``connect`` | ``connect=URL`` | ``save=FILE`` → (mode, argument)."""
    mode, _, arg = str(target).partition("=")
    mode = mode.strip().lower()
    if mode not in MODES or (mode == "save" and not arg) or (mode == "spawn" and arg):
        raise ViewerError(
            f"live view target {target!r}: use spawn, connect, connect=URL or save=FILE.rrd"
        )
    return mode, (arg or None)


def spawn_viewer(port: int = 9876) -> str:
    """Start a rerun viewer (or find the one already listening on ``port``) and return the URL
    that ``connect=URL`` takes.  For a run of several replication processes: spawn once in the
    parent, then give every worker ``connect=URL``, so they share one viewer."""
    try:
        rr.spawn(port=port, connect=False, executable_path=find_viewer())
    except ViewerError:
        raise
    except Exception as exc:
        raise ViewerError(f"could not start the rerun viewer: {exc}") from None
    return f"rerun+http://127.0.0.1:{port}/proxy"


def check_viewer(url: str | None, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """One TCP connect to the viewer at ``url`` (``connect=URL``), or ViewerError."""
    url = url or DEFAULT_URL
    try:
        parts = urlsplit(url)
        host, port = parts.hostname, parts.port or 9876
    except ValueError:
        host = port = None
    if not host or not parts.scheme.startswith("rerun") and parts.scheme not in ("http", "https"):
        raise ViewerError(f"live view: {url!r} is not a rerun viewer URL (like {DEFAULT_URL})")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise ViewerError(f"cannot reach a rerun viewer at {url}: {files.why(exc)} (start one "
                          "with `rerun`, or use --rerun spawn or save=FILE.rrd)") from None


def check_target(target: str) -> None:
    """A live-view target that can be used, checked before any work: a viewer that answers,
    a file name that is free (ViewerError otherwise)."""
    mode, arg = parse_target(target)
    if mode == "connect":
        check_viewer(arg)
    elif mode == "save":
        try:
            files.check_new_file(arg)
        except files.WriteError as e:
            raise ViewerError(f"live view: {e}") from None
