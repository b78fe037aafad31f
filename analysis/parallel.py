"""The report's parts in two processes: a second one writes some of them while this one writes
the others.

Once the logs are read, the report's parts are independent: each takes a Context (the collected
data and the report's folder), writes its tables and figures into the folder and returns its
blocks.  Drawing is most of their time, and matplotlib runs on one core, so on a machine with a
second core a second process takes a share of the parts (report.SECOND).  It is started before
the logs are read, so that its imports (matplotlib's above all) are paid while this process
reads, and it is handed the collected data, which are small (a row per trial, per word and
epoch, a few thousand hidden states), when they are ready.  The report is the same, byte for
byte, as one process writes it: each part runs as ``run_part`` runs it here, and its files and
blocks take their places in the report's order.

The second process is ``python -m grounding.analysis.parallel``, talked to by pickles over its
standard input and output (its own prints go to standard error), with this process's
``sys.path``: it imports the modules this one does, and never the script that called
write_report (a multiprocessing child would run a script without a ``__main__`` guard again).
It runs in a session of its own, away from the terminal's Ctrl-C (this process stops it:
``close``), ends when this process goes away (its input closes), and leaves by ``os._exit``
once it has answered, so that nobody waits for its interpreter's teardown.  A failure in it
is raised here as it was raised there.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import traceback
from collections.abc import Callable
from pathlib import Path

from .document import Block
from .sections import Context

Part = Callable[[Context], list[Block]]
Done = tuple[list[Block], dict[str, str]]  # a part's blocks, and the files it wrote


def run_part(part: Part, data, out: Path) -> Done:
    """One part in a Context of its own: its blocks and the files it wrote, in order."""
    ctx = Context(data, out)
    return part(ctx), ctx.files


class SecondProcess:
    """A process that runs the parts it is handed (``start``) and gives back what they did
    (``results``)."""

    def __init__(self) -> None:
        # a session of its own: a Ctrl-C at the terminal, or a SIGTERM to the command's
        # process group, reaches this process alone, which stops it (``close``)
        self._process = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, start_new_session=True)
        self._answered = False
        self._send(list(sys.path))

    def _send(self, value) -> None:
        try:
            pickle.dump(value, self._process.stdin, pickle.HIGHEST_PROTOCOL)
            self._process.stdin.flush()
        except BrokenPipeError:
            pass  # it died: ``results`` says so

    def start(self, parts: list[Part], data, out: Path) -> None:
        self._send((parts, data, out))
        self._process.stdin.close()

    def results(self) -> list[Done]:
        try:
            kind, value = pickle.load(self._process.stdout)
            self._answered = True
        except (EOFError, pickle.UnpicklingError):
            raise RuntimeError("the report's second process died (exit status "
                               f"{self._process.wait()})") from None
        if kind == "error":  # the exception as it was raised there (an AnalysisError stays one)
            error, where = value
            error.add_note(f"raised in the report's second process:\n{where}")
            raise error
        return value

    def close(self) -> None:
        """Stop it: once it has answered it is leaving; before, the report stopped, and what
        it is doing is of no use."""
        for stream in (self._process.stdin, self._process.stdout):
            if not stream.closed:
                stream.close()
        if not self._answered:
            self._process.kill()
        try:
            self._process.wait(5)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()


def _serve() -> None:
    source = sys.stdin.buffer
    answer = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever the parts print goes to standard error, not into the answer
    try:
        sys.path[:] = pickle.load(source)
        from . import report  # noqa: F401  the parts' imports, while the logs are read
        from .plots import warm

        warm()
        parts, data, out = pickle.load(source)
        reply = ("done", [run_part(part, data, out) for part in parts])
    except EOFError:  # the report stopped before handing anything over
        os._exit(0)
    except BaseException as e:  # noqa: BLE001  any failure is the report's to raise
        reply = ("error", (e, traceback.format_exc()))
    try:
        pickle.dump(reply, answer, pickle.HIGHEST_PROTOCOL)
        answer.flush()
    except OSError:  # the report stopped meanwhile (its own error, a Ctrl-C): nobody to tell
        pass
    os._exit(0)


if __name__ == "__main__":
    _serve()
