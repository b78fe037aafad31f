"""The step log's batches (logging/step_records.py): a replication hands its records to
the MCAP writer a chunk at a time, and the file must be the one that a write_steps and a
write_trial call per block and trial always gave, byte for byte, at any chunk size and level,
and after an error.  ``Unbatched`` is that reference: it forwards each call, and as it has no
``batch`` the session hands it every block and trial as it is made."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.config.experiment import load_config
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import run_replication
from grounding.logging import schema
from grounding.logging.sink import UNBATCHED, batch_of, write_batch
from grounding.logging.step_records import StepRecorder
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf

CFG = load_config(preset="smoke")
LEXICON = Lexicon.load()


class Unbatched:
    """Forwards every call to ``inner``, one at a time."""

    def __init__(self, inner):
        self.inner = inner

    def write_steps(self, steps, log_time_ns):
        self.inner.write_steps(steps, log_time_ns)

    def write_trial(self, trial, log_time_ns):
        self.inner.write_trial(trial, log_time_ns)

    def close(self):
        self.inner.close()


class Calls:
    """Records the calls it is given, as (kind, copy of rows, times)."""

    def __init__(self):
        self.calls = []

    def write_steps(self, steps, log_time_ns):
        self.calls.append(("steps", steps.copy(), np.array(log_time_ns)))

    def write_trial(self, trial, log_time_ns):
        self.calls.append(("trial", np.array(trial).copy(), log_time_ns))

    def close(self):
        pass


def logged(path, batched: bool, on_stage_end=None, **writer):
    with McapLogWriter(path, urdf=robot_urdf(), words=LEXICON.by_unit(),
                       metadata={"run": {"seed": "0"}}, **writer) as log:
        assert batch_of(log) != UNBATCHED
        sink = log if batched else Unbatched(log)
        try:
            run_replication(CFG, LEXICON, 0, StepRecorder(
                sink, time_step=CFG.sim.time_step, steps=writer.get("level") != "trials"),
                            on_stage_end=on_stage_end)
        except RuntimeError:
            pass
    return path.read_bytes()


@pytest.mark.parametrize("writer", [
    {},  # the default chunk: a chunk is closed a few times a run
    {"chunk_size": 1 << 13},  # a chunk every ~20 steps: closed inside an action's block
    {"level": "trials"},
    {"level": "trials", "chunk_size": 300},  # a chunk every few trials
])
def test_a_batched_log_is_the_file_of_one_call_per_block(tmp_path, writer):
    assert logged(tmp_path / "a.mcap", True, **writer) == \
        logged(tmp_path / "b.mcap", False, **writer)


def test_what_was_made_before_an_error_between_trials_is_logged(tmp_path):
    """A checkpoint that cannot be written ends the replication at BG's end: the steps the
    batch held are in the log all the same, as when each went to the writer at once."""
    def fail(stage, network, rng):
        raise RuntimeError("the checkpoint's disk is full")

    a = logged(tmp_path / "a.mcap", True, on_stage_end=fail, chunk_size=1 << 13)
    assert a == logged(tmp_path / "b.mcap", False, on_stage_end=fail, chunk_size=1 << 13)


def batch(times_steps, times_trials):
    steps = schema.empty_steps(len(times_steps))
    steps["step"] = np.arange(len(steps))
    trials = schema.empty_trials(len(times_trials))
    trials["trial"] = np.arange(len(trials))
    return (steps, np.array(times_steps, np.uint64), trials,
            np.array(times_trials, np.uint64))


def test_a_sink_without_batches_gets_the_calls_the_batch_stands_for():
    steps, st, trials, tt = batch([1, 2, 3, 4, 5, 6], [3, 3, 5])
    sink = Calls()
    write_batch(sink, steps, st, trials, tt)
    got = [(kind, rows["step"].tolist() if kind == "steps" else int(rows["trial"]))
           for kind, rows, _ in sink.calls]
    # each trial after the steps logged at or before its time; a trial at the same time as
    # the one before it follows it at once
    assert got == [("steps", [0, 1, 2]), ("trial", 0), ("trial", 1), ("steps", [3, 4]),
                   ("trial", 2), ("steps", [5])]
    assert [c[2].tolist() for c in sink.calls if c[0] == "steps"] == [[1, 2, 3], [4, 5], [6]]


def test_the_writers_batch_is_the_file_of_its_calls_in_order(tmp_path):
    steps, st, trials, tt = batch([1, 2, 3, 4, 5, 6], [3, 3, 5])
    paths = []
    for name, batched in (("a", True), ("b", False)):
        path = tmp_path / f"{name}.mcap"
        with McapLogWriter(path, urdf="<robot/>", words=["A"], metadata={}) as log:
            write_batch(log if batched else Unbatched(log), steps, st, trials, tt)
        paths.append(path.read_bytes())
    assert paths[0] == paths[1]


def test_the_writers_batch_checks_its_times(tmp_path):
    with McapLogWriter(tmp_path / "a.mcap", urdf="<robot/>", words=["A"], metadata={}) as log:
        log.write_batch(*batch([5, 6], [6]))
        with pytest.raises(ValueError, match="backwards"):  # before what is written
            log.write_batch(*batch([7], [5]))
        with pytest.raises(ValueError, match="backwards"):  # decreasing within a block
            log.write_batch(*batch([9, 8], []))
        with pytest.raises(ValueError, match="one log time per row"):
            log.write_batch(*batch([9], [10])[:3], np.zeros(2, np.uint64))
