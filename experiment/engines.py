"""Where replications run: a local process pool, or Ray; Ctrl-C and dying workers, once.

A task is ``fn(job)`` for a picklable ``Job``, returning its result (a replication's
rep-XXX.json data).  Both engines call ``on_result(key, job, result)`` in the parent as each
task ends, and return False if the user interrupted them.

Local pool.  Spawn processes, at most ``workers`` tasks in flight.  A Ctrl-C or a SIGTERM
asks every worker to stop after its current trial (``stop_requested``), so every log is closed
properly and every finished replication is kept; workers ignore SIGINT themselves, take a
SIGTERM (the process group's, from ``timeout``, Slurm or ``docker stop``) as that same request,
and a signal that lands while the pool shuts down only makes it wait on.  Workers die with
their parent: each asks the kernel for a SIGTERM when its parent dies (Linux's
``PR_SET_PDEATHSIG``), and a watchdog thread sees the parent gone where that is missing.  An
orphaned worker stops after its current trial, closes its log, writes nothing more and exits,
at the latest ``ORPHAN_GRACE_S`` after its parent died, so no process outlives the command.
When a worker dies (the pool breaks: a crash, the OOM killer) the tasks that were in flight
are the suspects: each is run again alone (a task is a pure function of its job, and clears
what its aborted attempt left), and one that kills its worker alone is reported as failed,
while the others go on.  An exception out of a task, of any type, fails that task only.
Workers may report progress (``report_progress``, e.g. steps done), which the parent hands to
``progress``, and notes (``report_note``), which it says once each.

Ray.  ``connect_ray`` joins a running cluster (checked first with a short TCP connect, because
Ray itself waits minutes for a missing head) or starts a local instance; ``run_ray`` runs the
tasks there, 1 CPU each.  Ray is the optional extra ``[ray]``, imported only here.
"""

from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
import queue as queue_mod
import signal
import socket
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from grounding.core.errors import GroundingError, MissingExtraError
from grounding.learner.replication import ReplicationResult, replication_seed

RAY_CONNECT_TIMEOUT_S = 3.0
POLL_S = 0.2
# How often a worker sends its progress.  A put wakes the queue's feeder thread, which pickles
# and writes it: once a trial that was a thread switch every trial, on a
# core the other worker needs; the bar refreshes at POLL_S anyway.
PROGRESS_EVERY_S = 0.25

OnResult = Callable[[Any, Any, dict], None]
WATCHDOG_S = 0.5  # how often a worker looks whether its parent is still there
ORPHAN_GRACE_S = 10.0  # an orphaned worker's time to close its log before it exits anyway
_PR_SET_PDEATHSIG = 1


class EngineError(GroundingError):
    """An engine that cannot start: an unreachable Ray address, a Ray that will not start."""


def _stderr(text: str) -> None:
    print(text, file=sys.stderr)


# ---------------------------------------------------------------------- worker side
_progress: Any = None
_stop: Any = None
_parent = 0  # the pool worker's parent, 0 outside a pool
_signalled = threading.Event()  # a SIGTERM (its group's, or its parent's death) came
_busy = threading.Event()  # a task is running in this worker


def _init_worker(progress_queue, stop_event, parent: int) -> None:
    """Workers leave Ctrl-C to the parent, which asks them to stop between trials; a SIGTERM
    asks the same; and they die with the parent."""
    global _progress, _stop, _parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: _signalled.set())
    _progress, _stop, _parent = progress_queue, stop_event, parent
    _die_with_parent()
    threading.Thread(target=_watchdog, name="parent-watchdog", daemon=True).start()


def _die_with_parent() -> None:
    """A SIGTERM from the kernel when the parent dies (Linux); elsewhere the watchdog."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if orphaned():  # it died before the request was made
        _signalled.set()


def orphaned() -> bool:
    """From a task: the process that started this worker is gone."""
    return _parent != 0 and os.getppid() != _parent


def _watchdog() -> None:
    while not orphaned():
        time.sleep(WATCHDOG_S)
    _signalled.set()  # a task stops after its current trial (and _task exits) ...
    deadline = time.monotonic() + ORPHAN_GRACE_S
    while _busy.is_set() and time.monotonic() < deadline:
        time.sleep(WATCHDOG_S)
    os._exit(1)  # ... an idle or stuck worker goes now


_unsent: dict[Any, int] = {}
_sent_at = 0.0


def report_progress(key: Any, n: int) -> None:
    """From a task: ``n`` more units done (nothing happens outside a pool that asked).  Sent
    every PROGRESS_EVERY_S, and whatever is left when the task ends (``_task``)."""
    if _progress is None:
        return
    _unsent[key] = _unsent.get(key, 0) + n
    if time.monotonic() - _sent_at >= PROGRESS_EVERY_S:
        _send_progress()


def report_note(text: str) -> None:
    """From a task: a note for the user (a world that cannot step through pybullet's C API,
    say), said once in the parent however many tasks report it; outside a pool that asked for
    progress, once a process on stderr."""
    if _progress is None:
        if text not in _noted:
            _noted.add(text)
            _stderr(f"note: {text}")
        return
    _progress.put((None, text))


_noted: set[str] = set()


def _send_progress() -> None:
    global _sent_at
    for key, n in _unsent.items():
        _progress.put((key, n))
    _unsent.clear()
    _sent_at = time.monotonic()


def _task(fn: Callable[[Any], dict], job) -> dict:
    """A task in a pool worker: its progress is all sent before its result; an orphaned
    worker (its parent died) exits at once instead, since nobody reads either."""
    _busy.set()
    try:
        result = fn(job)
    finally:
        _busy.clear()
        if orphaned():
            os._exit(1)
        if _progress is not None:
            _send_progress()
    return result


def stop_requested() -> bool:
    """From a task: the parent was interrupted, this worker got a SIGTERM, or its parent
    died; stop after the current trial."""
    return _signalled.is_set() or _stop is not None and _stop.is_set()


def failure(job, error: str, tb: str = "") -> dict:
    """The result of a replication that did not run through (rep-XXX.json's fields)."""
    seed = replication_seed(job.config.seed, job.index)
    result = ReplicationResult(index=job.index, seed=seed, completed=False, steps=0).to_json()
    return {**result, "error": error, "traceback": tb}


# ---------------------------------------------------------------------- the local pool
def run_local(items: list[tuple[Any, Any]], workers: int, on_result: OnResult,
              fn: Callable[[Any], dict], *, progress: Callable[[int], None] | None = None,
              notice: Callable[[str], None] = _stderr) -> bool:
    """Run ``fn(job)`` for every ``(key, job)`` on a spawn process pool; False if interrupted."""
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    updates = ctx.Queue() if progress is not None else None
    todo = deque(items)
    suspects: deque = deque()
    interrupted = False
    while (todo or suspects) and not interrupted:
        alone = bool(suspects)
        source = deque([suspects.popleft()]) if alone else todo
        pool = _Pass(ctx, stop, updates, progress, notice, 1 if alone else workers)
        crashed, interrupted = pool.run(source, on_result, fn)
        for key, job in crashed:
            if alone:
                on_result(key, job, failure(job, "the worker process died while running this "
                                                 "task (a crash or out of memory)"))
            else:
                suspects.append((key, job))
    return not interrupted


class _Pass:
    """One pool, until its source is empty, a worker dies, or the user interrupts."""

    def __init__(self, ctx, stop, updates, progress, notice, width: int):
        self.ctx, self.stop, self.updates = ctx, stop, updates
        self.progress, self.notice, self.width = progress, notice, width
        self.interrupted = False

    def run(self, source: deque, on_result: OnResult, fn) -> tuple[list, bool]:
        running: dict = {}
        crashed: list = []
        pool = ProcessPoolExecutor(max_workers=self.width, mp_context=self.ctx,
                                   initializer=_init_worker,
                                   initargs=(self.updates, self.stop, os.getpid()))
        try:
            while source or running:
                try:
                    if not self._step(pool, source, running, crashed, on_result, fn):
                        break
                except KeyboardInterrupt:
                    self._interrupt()
        except BaseException:
            self.stop.set()  # a bug in a task or here: the others stop soon, then raise
            self._shutdown(pool)
            raise
        self._shutdown(pool)
        self._drain()  # what the last tasks reported before they ended
        return crashed, self.interrupted  # what was never submitted stays in ``source``

    def _step(self, pool, source: deque, running: dict, crashed: list, on_result: OnResult,
              fn) -> bool:
        """Submit what fits, hand on what finished; False when this pass is over."""
        while source and len(running) < self.width and not self.interrupted and not crashed:
            key, job = source.popleft()
            running[pool.submit(_task, fn, job)] = (key, job)
        if not running:
            return False
        done, _ = wait(list(running), timeout=POLL_S, return_when=FIRST_COMPLETED)
        self._drain()
        for f in done:
            key, job = running.pop(f)
            try:
                result = f.result()
            except BrokenProcessPool:
                crashed.append((key, job))
                continue
            except Exception as e:  # the task raised past its own handler, or its result
                result = failure(job, f"{type(e).__name__}: {e}", traceback.format_exc())
            on_result(key, job, result)
        return not (crashed and not running)

    def _interrupt(self) -> None:
        """Ctrl-C or SIGTERM: running tasks stop after their current trial (said once)."""
        self.stop.set()
        if not self.interrupted:
            self.interrupted = True
            self.notice("stopping after the current trials (logs are being closed)...")

    def _shutdown(self, pool) -> None:
        """Wait for the workers to end, so that every log is closed; a Ctrl-C meanwhile (the
        pool shutting down after the last task, say) asks them to stop and waits on."""
        while True:
            try:
                pool.shutdown(wait=True)
                return
            except KeyboardInterrupt:
                self._interrupt()

    def _drain(self) -> None:
        """Hand on the progress the workers reported so far, and say their notes once."""
        if self.updates is None:
            return
        while True:
            try:
                _, n = self.updates.get_nowait()
            except queue_mod.Empty:
                return
            if isinstance(n, str):
                if n not in _noted:
                    _noted.add(n)
                    self.notice(f"note: {n}")
            else:
                self.progress(n)


# ---------------------------------------------------------------------- Ray
def check_ray_address(address: str, timeout: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Fail fast (one line) when nothing listens at a Ray address; Ray itself waits minutes."""
    if address in ("auto", "local"):
        return
    rest, default_port = address, 6379
    if rest.startswith("ray://"):
        rest, default_port = rest[len("ray://"):], 10001
    if "://" in rest:
        raise EngineError(f"--address {address!r} must be HOST:PORT or ray://HOST:PORT")
    host, sep, port = rest.rpartition(":")
    if not sep or "]" in port:
        host, port = rest, str(default_port)
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise EngineError(f"--address {address!r} must be HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as e:
        why = e.strerror or str(e) or type(e).__name__
        raise EngineError(f"cannot reach a Ray cluster at {address}: {why} (start one with "
                          "`ray start --head`, or leave out --address for a local one)") from None


def ray_module():
    """Ray, or a MissingExtraError saying which pip line installs it."""
    if importlib.util.find_spec("ray") is None:
        raise MissingExtraError("--engine ray", "ray")
    import ray

    return ray


def connect_ray(address: str | None, jobs: int) -> bool:
    """Ray up for this process; True if this call started (and so must stop) it."""
    import logging

    if address:
        check_ray_address(address)
    ray = ray_module()
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING,
                              "include_dashboard": False}
    if address:
        kwargs["address"] = address
    else:
        kwargs.update(address="local", num_cpus=jobs or os.cpu_count() or 1)
    try:
        ray.init(**kwargs)
    except Exception as e:  # Ray's own start-up timeout is a bare Exception
        hint = ("; on a loaded machine Ray may need longer to start than it waits: try again, "
                "or use --engine local" if "timed out" in str(e) else "")
        raise EngineError(f"cannot start Ray ({address or 'local'}): {_first_line(e)}{hint}"
                          ) from None
    return True


def _first_line(e: BaseException) -> str:
    return (str(e).strip().splitlines() or [type(e).__name__])[0]


def run_ray(items: list[tuple[Any, Any]], limit: int, on_result: OnResult,
            fn: Callable[[Any], dict]) -> bool:
    """Run ``fn(job)`` for every item as Ray tasks (1 CPU each); False if interrupted."""
    ray = ray_module()
    remote = ray.remote(num_cpus=1, max_retries=0)(fn)
    todo = deque(items)
    pending: dict = {}
    limit = limit or len(items) or 1
    try:
        while todo or pending:
            try:
                while todo and len(pending) < limit:
                    key, job = todo.popleft()
                    pending[remote.remote(job)] = (key, job)
                done, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            except Exception as e:  # the cluster itself went away (a dead head)
                raise EngineError(f"Ray stopped answering ({type(e).__name__}: "
                                  f"{_first_line(e)}); {len(pending) + len(todo)} tasks did not "
                                  "finish") from None
            for ref in done:
                key, job = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as e:  # the worker died, or Ray could not run the task
                    result = failure(job, f"Ray: {type(e).__name__}: {_first_line(e)}")
                on_result(key, job, result)
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        return False
    return True
