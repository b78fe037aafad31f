"""Ctrl-C and SIGTERM: the same orderly stop, and blocks that must not be cut short.

SIGTERM is what ``timeout``, systemd, Slurm and ``docker stop`` send, often to the whole
process group.  It gets what Ctrl-C gets: ``on_sigterm`` makes it raise ``Terminated``, a
KeyboardInterrupt, so every place that stops after the current trial and closes its logs on a
Ctrl-C does the same on it; the command line then says so and exits 143 (128 + 15) where a
Ctrl-C exits 130 (``terminated`` tells which came).

A KeyboardInterrupt can land between any two bytecodes of the main thread.  Where a block
leaves shared state half-updated if it stops part-way (a log's chunk bookkeeping, a run's last
words in its summary and manifest), the block runs with SIGINT and SIGTERM recorded rather
than raised, and each signal is handed to the handler that was there before when the block is
done: the user's Ctrl-C still does what it did (a KeyboardInterrupt, a run's "stop after this
trial", nothing if ignored), one block later, with the files whole.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

EXIT_SIGTERM = 128 + signal.SIGTERM
_DEFERRED = (signal.SIGINT, signal.SIGTERM)
_received: list[int] = []


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: stop as a Ctrl-C stops (exit status 143)."""


def _raise_terminated(signum, frame) -> None:
    _received.append(signum)
    raise Terminated("SIGTERM")


def on_sigterm() -> None:
    """From now on SIGTERM raises ``Terminated`` in the main thread (a command line's start)."""
    signal.signal(signal.SIGTERM, _raise_terminated)


def terminated() -> bool:
    """Whether a SIGTERM has arrived in this process (``on_sigterm``)."""
    return bool(_received)


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """The block runs whole; a Ctrl-C or SIGTERM during it reaches the previous handler when
    it ends.  Off the main thread (where no handler can be set and no signal lands) it only
    runs the block; if the block raises, its exception goes on and the signal is dropped
    with it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {s: signal.signal(s, lambda signum, _: caught.append(signum)) for s in _DEFERRED}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    for signum in dict.fromkeys(caught):
        handler = previous[signum]
        if callable(handler):  # Python's default_int_handler raises KeyboardInterrupt here
            handler(signum, None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)
