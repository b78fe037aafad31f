"""Which step backend a world gets: decided once, when the world is built.

The C API where it checks (sim/stepio/capi.py), else pybullet's Python functions, which give
the same data, slower.  A world whose demonstrator performs live steps through Python: its
demonstrator is driven by pybullet's Python functions there.  A world that wanted the C API
and could not have it says so, once in a process, on stderr (``announce``), and its backend's
name goes into the records of whatever ran in it (summary.json, the log's metadata).  Whoever
builds a world may take the note instead (``World(announce=...)``: a run's worker hands it to
the parent, which says it once for the whole run).
"""

from __future__ import annotations

import sys

from .base import StepIO
from .capi import CapiStepIO
from .capi_platform import Unusable
from .pyapi import PythonStepIO

_announced: set[str] = set()


def announce(note: str) -> None:
    """``note`` on stderr, the first time this process has it."""
    if note not in _announced:
        _announced.add(note)
        print(f"note: {note}", file=sys.stderr, flush=True)


def fallback_note(reason: str) -> str:
    return (f"pybullet's C API is not used here ({reason}); the world steps through "
            "pybullet's Python functions: the same data, slower")


def open_step_io(world, announce=announce) -> StepIO:
    """``world``'s step backend (see the module's text); its ``note`` says why it is not the
    C API's, where the C API was wanted, and goes to ``announce``."""
    if not world.config.demonstrator_replay:
        return PythonStepIO(world)
    try:
        return CapiStepIO.probe(world)
    except Unusable as e:
        io = PythonStepIO(world)
        io.note = fallback_note(str(e))
        announce(io.note)
        return io
