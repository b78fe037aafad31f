"""The physics' own time in a run: every ``stepSimulation`` timed where it happens.

An experiment's floor is its physics (docs/ARCHITECTURE.md, "Performance budget"): the steps it
takes times what a bare step of its world costs.  A bare step measured at rest, the robots
still, is cheaper than a step of a training world, whose arms swing, press on their stops and
push the object: bench/bench_sim.py measures both.  So a world times its own steps, and a run
can say how much of its time was physics.  The compiled loop reads the monotonic clock around
the step command it submits (sim/direct.py); the Python paths read the same clock
(``time.perf_counter_ns``) around ``pybullet.stepSimulation``.  Two clock reads cost tens of
nanoseconds against a step of tens of microseconds, and nothing here touches the physics.

A clock is one int64 array, so that compiled code can add to it: the C function to call
(``clock_gettime``; 0 where none was found: steps are then counted, not timed), a timespec of
scratch, the nanoseconds and the steps so far.

The clock is a wall clock (a thread's CPU clock is a system call, dearer to read): it
runs on while the thread waits for a core (beside another worker's log thread, say) or is
stopped (SIGSTOP, in tools/sliced.py's turns).  Such a wait lands in a physics step as often as
physics fills the thread's time, so ``Span`` gives the physics as CPU time: its share of the
span's wall time, times the CPU time the thread got in the span.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

ADDRESS, SECONDS, NANOSECONDS, TOTAL_NS, STEPS = range(5)
MONOTONIC = time.CLOCK_MONOTONIC  # the clock perf_counter_ns reads, on Linux and macOS alike


def _clock_gettime() -> int:
    try:
        return ctypes.cast(ctypes.CDLL(None).clock_gettime, ctypes.c_void_p).value or 0
    except (OSError, AttributeError):
        return 0


def new_clock() -> np.ndarray:
    clock = np.zeros(5, dtype=np.int64)
    clock[ADDRESS] = _clock_gettime()
    return clock


def timed_step(clock: np.ndarray, step, client: int) -> None:
    """``step(physicsClientId=client)`` (pybullet's stepSimulation), timed into ``clock``."""
    start = time.perf_counter_ns()
    step(physicsClientId=client)
    clock[TOTAL_NS] += time.perf_counter_ns() - start
    clock[STEPS] += 1


def seconds(clock: np.ndarray) -> float:
    """The wall-clock seconds of the clock's steps."""
    return int(clock[TOTAL_NS]) / 1e9


def steps(clock: np.ndarray) -> int:
    return int(clock[STEPS])


class Span:
    """A stretch of this thread's work, from its making: its wall and CPU time."""

    def __init__(self):
        self._wall, self._cpu = time.perf_counter(), time.thread_time()

    def physics_cpu_s(self, clock: np.ndarray) -> float:
        """The CPU seconds of the steps of a clock made within the span (see the module's
        text)."""
        wall = time.perf_counter() - self._wall
        cpu = time.thread_time() - self._cpu
        return seconds(clock) * min(1.0, cpu / wall) if wall > 0 else 0.0
