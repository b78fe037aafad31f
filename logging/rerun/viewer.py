"""The rerun viewer: finding it, opening a replay in it, and the live view's targets."""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr

from grounding.logging.errors import ViewerError

MODES = ("spawn", "connect", "save")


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
