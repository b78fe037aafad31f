"""A live rerun view of a training run: the replay's scene and signals, while the run runs.

``LiveSink`` wraps the run's own sink (the MCAP writer, or a NullSink), hands it every block
first and untouched, and streams a thinned copy to rerun: one step in ``k``, with ``k`` chosen
from the run's measured step rate so that about ``rate_hz`` steps a second reach the viewer
(training runs far faster than real time: nobody can watch every step, and a viewer that
receives every one falls behind and fills its memory).  Every trial's final and average posture
error is streamed (they are few), and stage and epoch changes are text events.

Rows are buffered and sent every ``flush_s`` seconds of wall time with the same bulk
``send_columns`` calls as the replay, so the run pays a few dozen calls per flush, not per step.
rerun's own threads encode and send in the background.  A viewer that goes away never stops the
run: a failure to stream is reported once (a warning) and the live view switches itself off.
"""

from __future__ import annotations

import math
import time
import uuid
import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import rerun as rr

from grounding.logging import schema
from grounding.logging.errors import LogWriteError, ViewerError
from grounding.logging.sink import StepSink

from .blueprint import blueprint
from .events import describe_changes
from .rrdfile import RrdFile
from .scene import APPLICATION_ID, Scene
from .viewer import check_viewer, find_viewer, parse_target

# Thinning keeps the steps whose global step is a multiple of the stride.  Strides are primes
# (after 1 and 2) so that the steps shown walk through every step of an action: a stride of
# 100 or 500 would show step 0 of each action, the reset posture, again and again.
_STRIDES = (1, 2, 3, 5, 11, 23, 53, 101, 211, 503, 1009, 2003, 5003, 10007, 20011, 50021, 100003)


class LiveSink:
    """A StepSink that forwards to ``inner`` and streams a thinned live view to rerun.

    ``target``: ``spawn`` (start a viewer, or join the one already on the port),
    ``connect`` / ``connect=URL`` (a running viewer, default ``rerun+http://127.0.0.1:9876/proxy``),
    or ``save=FILE.rrd``.  ``urdf``, ``words`` and ``metadata`` are what the run gives its log
    writer (the scene needs the robot, ``sim.object_size`` and the ``body`` record).
    ``replication`` names the recording (each replication is a recording of its own in the
    viewer).
    """

    def __init__(
        self,
        inner: StepSink,
        target: str = "spawn",
        *,
        urdf: str,
        words: Sequence[str],
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        replication: int = 0,
        rate_hz: float = 25.0,
        flush_s: float = 0.5,
        recording_name: str | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ):
        if not rate_hz > 0 or not flush_s > 0:
            raise ValueError("rate_hz and flush_s must be > 0")
        mode, arg = parse_target(target)
        self.inner = inner
        self.words = list(words)
        self.rate_hz = float(rate_hz)
        self.flush_s = float(flush_s)
        self.stride = 1
        self._clock = clock
        self._closed = False
        self._failed = False
        self._pending: list[np.ndarray] = []
        self._pending_times: list[np.ndarray] = []
        self._events: list[tuple[np.ndarray, np.ndarray, list[str], list[str]]] = []
        self._trials: list[tuple[np.ndarray, int]] = []
        self._previous: np.ndarray | None = None  # the last row seen, for change detection
        self._steps_shown = 0
        self._window_steps = 0
        self._window_start = clock()
        # the first flush comes early, to measure the run's rate before much is streamed
        self._next_flush = self._window_start + min(0.05, self.flush_s)
        self._last_trial = self._window_start

        self.scene = Scene.from_metadata(urdf, metadata or {})
        bp = blueprint(self.scene, live=True)
        self._file: RrdFile | None = None
        if mode == "save":  # written whole when the view closes (rrdfile.py says why)
            try:
                self._file = RrdFile(arg, APPLICATION_ID, uuid.uuid4())
            except LogWriteError as e:
                raise ViewerError(f"live view: {e}") from None
            self.rec = self._file.rec
            self._file.send_blueprint(bp)
        else:
            self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
            try:
                if mode == "spawn":
                    self.rec.spawn(executable_path=find_viewer(), default_blueprint=bp)
                else:
                    check_viewer(arg)  # once, with a timeout: or the run is slowed, not told
                    self.rec.connect_grpc(arg, default_blueprint=bp)
            except ViewerError:
                raise
            except Exception as exc:  # the bindings raise RuntimeError/ValueError
                raise ViewerError(f"live view ({target}): {exc}") from None
        self.rec.send_recording_name(recording_name or f"live: replication {replication}")
        self.scene.log_static(self.rec)

    # -- StepSink ---------------------------------------------------------------------------

    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        self.inner.write_steps(steps, log_time_ns)
        n = len(steps)
        if n == 0 or self._failed or self._closed:
            return
        self._window_steps += n
        prev = self._previous
        if prev is None or any(  # a stage or epoch begins in this block (they only go up)
            steps[f][-1] != prev[f] for f in ("stage", "epoch")
        ):
            rows, texts, levels = describe_changes(
                steps, self.words, previous=prev, detail="epoch"
            )
            if len(rows):
                self._events.append((steps[rows], np.asarray(log_time_ns)[rows], texts, levels))
        self._previous = steps[-1].copy()
        keep = np.flatnonzero(steps["step"] % self.stride == 0)
        if len(keep):
            self._pending.append(steps[keep])
            self._pending_times.append(np.asarray(log_time_ns)[keep])
        now = self._clock()
        if now >= self._next_flush:
            self._flush(now)

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        self.inner.write_trial(trial, log_time_ns)
        if self._failed or self._closed:
            return
        self._trials.append((np.asarray(trial).copy(), int(log_time_ns)))
        now = self._clock()
        # Trials far apart (a slow or interactive run: ``grounding talk``) are sent as they
        # end, or the last one would wait in the buffer for the next.
        slow = now - self._last_trial >= self.flush_s
        self._last_trial = now
        if slow or now >= self._next_flush:
            self._flush(now)

    def flush(self) -> None:
        """Send what is buffered now (an interactive caller, after an action)."""
        if not self._failed and not self._closed:
            self._flush(self._clock())

    def close(self) -> None:
        if self._closed:
            return
        try:
            if not self._failed:
                self._flush(self._clock())
            if self._file is not None:  # a file that cannot be written is an error
                try:
                    if not self._failed:
                        self._file.finish()
                finally:
                    self._file.close()
            else:
                if not self._failed:
                    try:
                        self.rec.flush(timeout_sec=10.0)
                    except Exception as exc:  # a viewer that went away: the log matters more
                        warnings.warn(f"live view: {exc}", RuntimeWarning, stacklevel=2)
                self.rec.disconnect()
        finally:
            self._closed = True
            self.inner.close()

    def __enter__(self) -> LiveSink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------

    @property
    def steps_shown(self) -> int:
        """Steps streamed so far (the rest were thinned out)."""
        return self._steps_shown

    def _flush(self, now: float) -> None:
        try:
            if self._pending:
                steps = np.concatenate(self._pending)
                times = np.concatenate(self._pending_times)
                cap = max(4, math.ceil(2 * self.rate_hz * (now - self._window_start)))
                if len(steps) > cap:  # a burst before the stride caught up: spread it out
                    pick = np.linspace(0, len(steps) - 1, cap).round().astype(np.int64)
                    steps, times = steps[pick], times[pick]
                self.scene.send_steps(self.rec, steps, times)
                self._steps_shown += len(steps)
            for steps, times, texts, levels in self._events:
                Scene.send_events(self.rec, steps, times, texts, levels)
            if self._trials:
                rows = np.array([t for t, _ in self._trials], dtype=schema.TRIAL_DTYPE)
                times = np.array([t for _, t in self._trials], np.int64)
                last = rows["first_step"].astype(np.int64) + rows["n_steps"] - 1
                Scene.send_trials(self.rec, rows, last, times)
        except Exception as exc:  # never let the view stop the run
            self._failed = True
            warnings.warn(
                f"live view switched off: {type(exc).__name__}: {exc}", RuntimeWarning,
                stacklevel=3,
            )
        finally:
            self._pending.clear()
            self._pending_times.clear()
            self._events.clear()
            self._trials.clear()
        elapsed = now - self._window_start
        if elapsed >= 0.5 * self.flush_s:  # re-measure the run's step rate at each flush
            rate = self._window_steps / elapsed
            wanted = max(1, math.ceil(rate / self.rate_hz))
            self.stride = next((s for s in _STRIDES if s >= wanted), _STRIDES[-1])
            self._window_steps = 0
            self._window_start = now
        self._next_flush = now + self.flush_s
