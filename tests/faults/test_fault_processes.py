"""Faults between processes, with real ones: a second writer, SIGTERM, a killed parent.

- One writer per sweep folder: a second `grounding sweep` into a running one is refused in one
  line naming the first one's PID, and touches nothing; the lock a killed sweep leaves is
  taken over by the next; a log that a live process still writes is never cleared away.
- SIGTERM (to the parent, or to its whole process group, as ``timeout``, Slurm and ``docker
  stop`` send it) gets what Ctrl-C gets: every log closed, the manifest ``interrupted``, one
  line, exit 143; `grounding talk` closes its log the same way.
- Workers die with their parent: after SIGKILL of the parent none survives.

The runs are the smoke preset's, slowed by ``slow-trials`` (inject/sitecustomize.py) so that
the signal lands while the workers are busy.  Nothing here asserts a duration: a process's
end is waited for within a bound that only a hang exceeds.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
from fault_support import INJECT, TIMEOUT_S, grounding
from test_fault_cases import fault_sweep  # noqa: F401  (the shared sweep, a fixture)

from grounding.config.experiment import load_config
from grounding.learner.curriculum import total_steps
from grounding.learner.lexicon import Lexicon
from grounding.logging.reader import read_log

QUIET = ("--preset", "smoke", "--quiet", "--no-report", "--no-replay")
# a smoke replication's logged steps, whatever the default transfer
SMOKE_STEPS = total_steps(Lexicon.load(None), load_config(preset="smoke").curriculum)
SWEEP = ("sweep", "--preset", "smoke", "--quiet", "--grid", "imitation.alpha=0.5",
         "--seeds", "2", "--jobs", "2", "--log", "steps")
BOUND_S = 60  # a process still there after this is one that would never go


def _start(*args: str, pace: float = 0.0) -> subprocess.Popen:
    """`grounding ARGS` in a session (process group) of its own, as a shell job would be;
    ``pace``: seconds each trial of each replication sleeps after it (``slow-trials``)."""
    env = dict(os.environ)
    if pace:
        env.update(PYTHONPATH=str(INJECT), GROUNDING_FAULTS=f"slow-trials@{pace}")
    return subprocess.Popen([sys.executable, "-m", "grounding.cli.main", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


@contextlib.contextmanager
def _running(*args: str, pace: float = 0.0) -> Iterator[subprocess.Popen]:
    """``_start``, and whatever the test does, its process group killed at the end."""
    p = _start(*args, pace=pace)
    try:
        yield p
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()


def _wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + BOUND_S
    while not condition():
        assert time.monotonic() < deadline, f"still waiting for {what}"
        time.sleep(0.05)


def _descendants(pid: int) -> list[int]:
    """The processes ``pid`` started (its pool's workers, their resource tracker)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1]
                                               .split()[1])
            except (OSError, ValueError, IndexError):
                continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, parent in parents.items() if parent == p]
        out += kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")  # a zombie has ended: only its exit status is left


def _busy(folder: Path, logs: int, pattern: str = "rep-*.mcap") -> None:
    """Wait until ``logs`` logs are being written under ``folder``, and a little more, so
    that the workers are in their trials (each slowed by its ``pace``)."""
    _wait_for(lambda: len(list(folder.rglob(pattern))) >= logs, "the logs")
    time.sleep(1.5)


def _logs_closed(folder: Path) -> list[int]:
    """Every log under ``folder``, read: each finished (closed in order), its step count."""
    counts = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an unfinished log warns: that would be a failure
        for log in sorted(folder.rglob("*.mcap")):
            data = read_log(log)
            assert data.complete, log
            counts.append(len(data.steps))
    return counts


def _finish(p: subprocess.Popen) -> tuple[int, str, str]:
    out, err = p.communicate(timeout=TIMEOUT_S)
    return p.returncode, out, err


if not sys.platform.startswith("linux"):
    pytest.skip("reads /proc to find the workers", allow_module_level=True)


def test_a_second_sweep_is_refused_and_sigterm_to_the_group_stops_the_first(tmp_path):
    out = tmp_path / "sweep"
    with _running(*SWEEP, "--out", str(out), pace=0.2) as first:  # 18 s a task: signalled
        _busy(out, logs=2)
        workers = _descendants(first.pid)
        second = grounding(*SWEEP, "--out", str(out))
        assert second.code == 2, second.stderr
        assert second.first_line == (
            f"grounding sweep: error: {out} is in use: another grounding process (PID "
            f"{first.pid}) is writing this sweep; wait for it to end (or stop it), or choose "
            "another --out")
        assert "Traceback" not in second.stderr
        os.killpg(first.pid, signal.SIGTERM)  # what timeout, Slurm and docker stop send
        code, _, err = _finish(first)
    assert code == 143, err
    assert err.strip().splitlines()[-1] == (
        "grounding sweep: terminated (SIGTERM): stopped as Ctrl-C stops, every log closed; "
        "exit status 143")
    assert "Traceback" not in err
    _wait_for(lambda: not any(_alive(w) for w in workers), "the workers to end")
    combination = out / "imitation.alpha=0.5"
    assert json.loads((combination / "manifest.json").read_text())["status"] == "interrupted"
    assert json.loads((out / "sweep.json").read_text())["status"] == "interrupted"
    assert all(n < SMOKE_STEPS for n in _logs_closed(out))  # stopped part-way, each log whole
    assert not (out / ".grounding.lock").exists()


def test_sigkill_of_a_sweep_leaves_no_worker_and_the_sweep_resumes(tmp_path):
    out = tmp_path / "sweep"
    with _running(*SWEEP, "--out", str(out), pace=0.2) as first:
        _busy(out, logs=2)
        workers = _descendants(first.pid)
        assert len(workers) >= 2
        os.kill(first.pid, signal.SIGKILL)
        first.communicate(timeout=TIMEOUT_S)
        _wait_for(lambda: not any(_alive(w) for w in workers), "the orphaned workers to end")
    assert (out / ".grounding.lock").exists()  # left by the killed sweep: its lock is gone
    again = grounding(*SWEEP, "--out", str(out))
    assert again.code == 0, again.stderr
    assert "2 tasks run, 0 already finished" in again.stdout
    assert _logs_closed(out) == [SMOKE_STEPS, SMOKE_STEPS]


def test_sigterm_to_a_run_closes_every_log_and_exits_143(tmp_path):
    """SIGTERM to the parent alone (``timeout``'s way; the group's is the sweep test's)."""
    out = tmp_path / "run"
    with _running("run", *QUIET, "--replications", "2", "--jobs", "2", "--out", str(out),
                  pace=0.2) as run:
        _busy(out, logs=2)
        workers = _descendants(run.pid)
        os.kill(run.pid, signal.SIGTERM)
        code, stdout, err = _finish(run)
    assert code == 143, err
    assert "stopping after the current trials (logs are being closed)" in err
    assert err.strip().splitlines()[-1].startswith("grounding run: terminated (SIGTERM)")
    assert "Traceback" not in err and "(interrupted;" in stdout
    _wait_for(lambda: not any(_alive(w) for w in workers), "the workers to end")
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert len(_logs_closed(out)) == 2


def test_sigterm_to_a_talk_session_closes_its_log(smoke_run, tmp_path):
    run = shutil.copytree(smoke_run, tmp_path / "talk")
    script = tmp_path / "lesson.txt"
    script.write_text("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD\n")
    with _running("talk", str(run), "--script", str(script), "--epochs", "60000") as talk:
        _busy(run, logs=2, pattern="talk-*.mcap")  # the session's first, then WAVE's
        os.kill(talk.pid, signal.SIGTERM)
        code, _, err = _finish(talk)
    assert code == 143, err
    assert err.strip().splitlines()[-1].startswith("grounding talk: terminated (SIGTERM)")
    assert "Traceback" not in err
    assert len(_logs_closed(run)) == 2  # the steps taught so far, in a finished log


def test_a_log_that_a_live_process_writes_is_never_cleared(request, tmp_path):
    """A sweep re-runs a task whose result is missing, clearing what its attempt left; the
    log is held by a live process (a worker of an earlier sweep, say): the task fails, and
    the log is left as it was."""
    out = shutil.copytree(request.getfixturevalue("fault_sweep"), tmp_path / "sweep")
    combination = out / "imitation.alpha=0.5"
    (combination / "rep-000.json").unlink()
    log = combination / "rep-000.mcap"
    before = log.read_bytes()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import os, sys, time; from grounding.core import lock; "
         "fd = os.open(sys.argv[1], os.O_RDONLY); lock.lock_file(fd); print('held', "
         "flush=True); time.sleep(600)", str(log)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        r = grounding("sweep", "--preset", "smoke", "--grid", "imitation.alpha=0.5", "--seeds",
                      "1", "--log", "trials", "--quiet", "--out", str(out))
    finally:
        holder.kill()
        holder.wait()
    assert r.code == 1, r.stderr
    assert r.first_line == (
        f"grounding sweep: error: imitation.alpha=0.5 seed 0: {log} is being written by "
        "another live process (a worker of an earlier run of this folder?); it was left alone: "
        "run this again once that process has ended")
    assert log.read_bytes() == before
