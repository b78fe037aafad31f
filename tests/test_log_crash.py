"""A log whose writer died still reads up to its last complete chunk; Ctrl-C finishes it."""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fake_logs import write_fake_log

from grounding.logging.errors import IncompleteLogWarning, LogFormatError
from grounding.logging.reader import read_log

# the children import the fakes too (tools/fake_logs.py)
CHILD_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(Path(__file__).resolve().parents[1] / "tools"), os.environ.get("PYTHONPATH", "")])}


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    path = tmp_path_factory.mktemp("whole") / "run.mcap"
    steps, trials = write_fake_log(path, 40, chunk_size=30_000)
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    return path, steps, trials, chunks


def _cut(src, dst, size):
    dst.write_bytes(src.read_bytes()[:size])
    return dst


def _expected_steps(steps, chunks, size):
    done = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= size]
    end = max((c.message_end_time for c in done), default=-1)
    return int(((steps["step"].astype(np.int64) + 1) * 10_000_000 <= end).sum())


def test_cut_anywhere_reads_every_complete_chunk(whole, tmp_path):
    path, steps, trials, chunks = whole
    total = path.stat().st_size
    c = chunks[len(chunks) // 2]
    end_of_chunk = c.chunk_start_offset + c.chunk_length
    cuts = [
        end_of_chunk,  # exactly after a chunk, before its message index
        end_of_chunk + 5,  # inside the message index
        c.chunk_start_offset + c.chunk_length // 2,  # inside a chunk
        c.chunk_start_offset + 3,  # inside a chunk's record header
        chunks[-1].chunk_start_offset + chunks[-1].chunk_length + 1,  # after the last chunk
        total - 1,  # inside the closing magic
        total - 40,  # inside the summary / footer
    ]
    for size in cuts:
        cut = _cut(path, tmp_path / f"cut{size}.mcap", size)
        with pytest.warns(IncompleteLogWarning, match="never finished"):
            log = read_log(cut)
        assert not log.complete
        n = _expected_steps(steps, chunks, size)
        assert len(log.steps) == n, size
        assert log.steps.tobytes() == steps[:n].tobytes()
        assert log.trials.tobytes() == trials[: len(log.trials)].tobytes()
        assert log.urdf and log.metadata["run"] == {"seed": "0"}


def test_cut_before_metadata_is_a_format_error(whole, tmp_path):
    path = whole[0]
    with pytest.raises(LogFormatError):
        read_log(_cut(path, tmp_path / "stub.mcap", 40))


CHILD = textwrap.dedent(
    """
    import sys, time
    from fake_logs import run_blocks, FAKE_URDF, FAKE_WORDS
    from grounding.logging.writer import McapLogWriter
    n_ready, chunk_size = int(sys.argv[2]), int(sys.argv[3])
    with McapLogWriter(sys.argv[1], urdf=FAKE_URDF, words=FAKE_WORDS, metadata={},
                       chunk_size=chunk_size) as w:
        for i, (block, times, row, t) in enumerate(run_blocks(10**6)):
            w.write_steps(block, times)
            w.write_trial(row, t)
            if i + 1 == n_ready:
                print("ready", flush=True)
            if i + 1 >= n_ready:
                time.sleep(0.01)
    """
)


def _child(path, n_ready, chunk_size):
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), str(n_ready), str(chunk_size)],
        stdout=subprocess.PIPE,
        text=True,
        env=CHILD_ENV,
    )
    assert proc.stdout.readline().strip() == "ready"
    return proc


def test_sigkilled_writer_leaves_every_flushed_step(tmp_path):
    path = tmp_path / "killed.mcap"
    # 20 kB chunks: each 100-step block (36 kB) closes a chunk, so when the child says ready
    # all steps of the first 25 trials have been handed over, the last of them perhaps still
    # being compressed on the background thread; the trial rows lag one chunk
    proc = _child(path, 25, 20_000)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)  # a guard against a hang, not a time limit: a loaded machine is slow
    assert proc.returncode == -signal.SIGKILL
    with pytest.warns(IncompleteLogWarning):
        log = read_log(path)
    assert not log.complete
    assert len(log.steps) >= 2400 and len(log.steps) % 100 == 0
    assert (log.steps["step"] == np.arange(len(log.steps))).all()
    assert len(log.trials) >= 23


def test_sigkill_loses_at_most_a_mebibyte_of_steps(tmp_path):
    """At the default chunk size (0.5 MiB), a SIGKILL loses the chunk being filled and at most
    the one before it, still being compressed on the background thread: 1 MiB of steps."""
    from grounding.logging.writer import DEFAULT_CHUNK_SIZE

    chunk = DEFAULT_CHUNK_SIZE["steps"]
    path = tmp_path / "killed.mcap"
    proc = _child(path, 60, chunk)  # 6000 steps written: several full chunks + an open one
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)  # a guard against a hang, not a time limit: a loaded machine is slow
    with pytest.warns(IncompleteLogWarning):
        log = read_log(path)
    per_chunk = chunk // 361 + 100
    assert 6000 - 2 * per_chunk <= len(log.steps) <= 6000 + 100
    assert 2 * chunk <= 1 << 20
    assert (log.steps["step"] == np.arange(len(log.steps))).all()


def test_ctrl_c_finishes_the_file(tmp_path):
    path = tmp_path / "interrupted.mcap"
    proc = _child(path, 5, 1 << 20)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)  # a guard against a hang, not a time limit: a loaded machine is slow
    assert proc.returncode != 0
    log = read_log(path)  # no warning: a complete file
    assert log.complete and len(log.steps) >= 500
    assert (log.steps["step"] == np.arange(len(log.steps))).all()


# The chunk thread holds a chunk in flight and sends the Ctrl-C itself, so it lands while the
# main thread waits for that chunk (McapContainer.drain) before handing over the next; the
# chunk is written once the Ctrl-C has reached the caller, and fails if the caller waited on.
WAIT_INTERRUPTED = textwrap.dedent(
    """
    import os, signal, sys, threading, time
    from grounding.logging import container
    from fake_logs import run_blocks, FAKE_URDF, FAKE_WORDS
    from grounding.logging.writer import McapLogWriter
    real, armed, let_go = container.McapContainer._write_chunk, threading.Event(), threading.Event()

    def held(self, *job):  # the chunk stays in flight until the caller has seen the Ctrl-C
        if armed.is_set():
            armed.clear()
            time.sleep(0.2)
            os.kill(os.getpid(), signal.SIGINT)
            if not let_go.wait(30):
                raise OSError("the caller kept waiting for the chunk after the Ctrl-C")
        real(self, *job)

    container.McapContainer._write_chunk = held
    with McapLogWriter(sys.argv[1], urdf=FAKE_URDF, words=FAKE_WORDS, metadata={}) as w:
        for i, (block, times, row, t) in enumerate(run_blocks(20)):
            w.write_steps(block, times)
            w.write_trial(row, t)
            if i in (9, 10):
                armed.set() if i == 9 else None
                try:
                    w.flush()
                except KeyboardInterrupt:
                    let_go.set()
                    raise
                print("flushed", i, flush=True)
    """
)


def test_ctrl_c_while_a_chunk_is_in_flight_loses_nothing(tmp_path):
    path = tmp_path / "interrupted.mcap"
    proc = subprocess.run([sys.executable, "-c", WAIT_INTERRUPTED, str(path)],
                          capture_output=True, text=True, timeout=60, env=CHILD_ENV)
    assert "KeyboardInterrupt" in proc.stderr and proc.returncode != 0
    assert proc.stdout.split() == ["flushed", "9"]  # the Ctrl-C cut the second flush short
    log = read_log(path)  # no warning: finished, with every step written before the Ctrl-C
    assert log.complete
    assert (log.steps["step"] == np.arange(1100)).all()
    assert len(log.trials) == 11


FULL_DISK = textwrap.dedent(
    """
    import resource, signal, sys
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, resource.RLIM_INFINITY))
    from grounding.logging.errors import LogError
    from fake_logs import write_fake_log
    try:
        write_fake_log(sys.argv[1], 100, chunk_size=50_000)
    except LogError as exc:
        print(exc)
        sys.exit(3)
    """
)


def test_full_disk_is_one_line_and_leaves_a_readable_prefix(tmp_path):
    path = tmp_path / "full.mcap"
    proc = subprocess.run(
        [sys.executable, "-c", FULL_DISK, str(path)], capture_output=True, text=True, timeout=60,
        env=CHILD_ENV,
    )
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr == ""
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and "too large" in lines[0].lower()
    assert path.stat().st_size <= 300_000
    with pytest.warns(IncompleteLogWarning):
        log = read_log(path)
    assert len(log.steps) > 0
    assert (log.steps["step"] == np.arange(len(log.steps))).all()


def test_rerun_recovers_the_same_steps_as_read_log(whole, tmp_path):
    from rerun.chunk import McapReader

    path, steps, _, chunks = whole
    c = chunks[len(chunks) // 2]
    cut = _cut(path, tmp_path / "cut.mcap", c.chunk_start_offset + c.chunk_length // 2)
    with pytest.warns(IncompleteLogWarning):
        ours = len(read_log(cut).steps)
    reader = McapReader(cut, recover=True, include_topic_regex=["^/step$"])
    theirs = sum(ch.num_rows for ch in reader.stream() if not ch.is_static)
    assert theirs == ours == _expected_steps(steps, chunks, cut.stat().st_size)


def test_writer_left_open_at_exit_is_finished_silently(tmp_path):
    """A script that never closes its writer: the finalizer runs after the interpreter has
    shut its thread pools, and must still write the last chunk and the summary."""
    path = tmp_path / "open.mcap"
    child = textwrap.dedent(
        """
        import sys
        from fake_logs import run_blocks, FAKE_URDF, FAKE_WORDS
        from grounding.logging.writer import McapLogWriter
        w = McapLogWriter(sys.argv[1], urdf=FAKE_URDF, words=FAKE_WORDS, metadata={})
        for i, (block, times, row, t) in enumerate(run_blocks(10**6)):
            w.write_steps(block, times)
            w.write_trial(row, t)
            if i == 30:
                break
        """)
    done = subprocess.run([sys.executable, "-c", child, str(path)], capture_output=True,
                          text=True, timeout=60, env=CHILD_ENV)
    assert done.returncode == 0 and done.stderr == ""
    log = read_log(path)
    assert log.complete and len(log.trials) == 31
