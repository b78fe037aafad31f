"""Ctrl-C held over a block that must not be cut short.

A KeyboardInterrupt can land between any two bytecodes of the main thread.  Where a block
leaves shared state half-updated if it stops part-way (a log's chunk bookkeeping, a run's last
words in its summary and manifest), the block runs with SIGINT recorded rather than raised, and
the signal is handed to the handler that was there before when the block is done: the user's
Ctrl-C still does what it did (a KeyboardInterrupt, a run's "stop after this trial", nothing if
ignored), one block later, with the files whole.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """The block runs whole; a Ctrl-C during it reaches the previous handler when it ends.
    Off the main thread (where no handler can be set and no signal lands) it only runs the
    block; if the block raises, its exception goes on and the Ctrl-C is dropped with it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda *_: caught.append(1))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if not caught:
        return
    if callable(previous):  # Python's default_int_handler raises KeyboardInterrupt here
        previous(signal.SIGINT, None)
    elif previous == signal.SIG_DFL:
        signal.raise_signal(signal.SIGINT)
