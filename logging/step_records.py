"""A session's records (learner/records.py) as /step and /trial rows, a chunk's worth at a time.

The recorder a run's experiment wires to its log.  An action's trace is filled straight into
preallocated STEP rows by one compiled pass (``_fill``), its trial's score is one row
assignment, and the sink sees one call a batch.  The sink says how large a batch is
(``sink.BatchSink.batch``).  The MCAP writer's is its chunk, counted in its records' bytes (the
steps' and the trials' apart: each channel has chunks of its own), so the batch is handed over
at the block or trial where the writer would have closed its chunks:
the file is the same as one call per block and trial gives, and a killed run loses no more
than it would.  A sink that takes no batches (the live view, `grounding talk`'s) is handed
every block and trial as it is made.
"""

from __future__ import annotations

import numba
import numpy as np

from grounding.logging.schema import (
    N_HIDDEN,
    PHASE_CODE,
    POSE,
    STAGE_CODE,
    TRIAL_DTYPE,
    empty_steps,
    empty_trials,
)
from grounding.logging.sink import StepSink, batch_of, write_batch

# A compiled fill, not nogil: it is short, and a thread that lets go of the GIL waits to get it
# back while the log's chunk thread runs Python.
jit = numba.njit(cache=True)
_NO_POSES_4 = (np.zeros((0, POSE)),) * 4


@jit
def _fill(b, times, dt_ns, a, c, first_step, stage, epoch, trial, phase, unit, cycle, lr,
          poses, demonstrator_base, imitator_base, demonstrator_object, imitator_object) -> None:
    """Row ``i`` of ``b`` (STEP rows) from row ``i + 1`` of the action's trace ``a``, whose
    columns ``c`` (learner.records.TraceColumns) says: one pass where numpy would take two
    dozen whole-column assignments.  Each value is rounded to float32 once, as numpy's
    assignment does, and the error is ``target - output`` in float64 first.  ``times[i]``:
    the sim time after the row's step, ``dt_ns`` a step."""
    for i in range(b.shape[0]):
        r, row = b[i], a[i + 1]
        times[i] = (first_step + 1 + i) * dt_ns
        r["step"] = (first_step + i) & 0xFFFFFFFF  # uint32, wrapping as numpy's cast did
        r["stage"] = stage
        r["epoch"] = epoch
        r["trial"] = trial
        r["trial_step"] = i
        r["phase"] = phase
        r["word"] = unit
        r["cycle"] = cycle
        for j in range(8):
            r["demonstrator_angles"][j] = row[c.demonstrator_angles + j]
            r["imitator_angles"][j] = row[c.imitator_angles + j]
            r["output"][j] = row[c.output + j]
            r["target"][j] = row[c.target + j]
            r["error"][j] = row[c.target + j] - row[c.output + j]
        for j in range(c.hidden_units):
            r["hidden"][j] = row[c.hidden + j]
        r["posture_error"] = row[c.posture_error]
        r["learning_rate"] = lr
        if poses:
            for k in range(7):
                r["demonstrator_base_pose"][k] = demonstrator_base[i, k]
                r["imitator_base_pose"][k] = imitator_base[i, k]
                r["demonstrator_object_pose"][k] = demonstrator_object[i, k]
                r["imitator_object_pose"][k] = imitator_object[i, k]


def fill(out: np.ndarray, times: np.ndarray, dt_ns: int, record) -> None:
    """The records of the first ``len(out)`` steps of ``record`` (an ActionRecord) into
    ``out`` (STEP rows) and their log times, ``dt_ns`` a step, into ``times``."""
    hidden = out.dtype["hidden"].shape[0] if out.dtype["hidden"].shape else 1
    if record.columns.hidden_units != hidden:
        raise ValueError(f"a step record holds {hidden} hidden units, not "
                         f"{record.columns.hidden_units}")
    rows, poses = out.shape[0], record.poses
    if poses is not None:
        rows_of = (poses.demonstrator_base, poses.imitator_base, poses.demonstrator_object,
                   poses.imitator_object)
        # attributes, not np.ndim/np.shape: numpy's calls are slow on the cold caches a
        # physics step leaves
        if any(r.ndim != 2 or r.shape[0] < rows or r.shape[1] != POSE for r in rows_of):
            raise ValueError(f"{rows} steps need poses of shape ({rows}, {POSE}), not "
                             f"{[r.shape for r in rows_of]}")
    else:
        rows_of = _NO_POSES_4
    _fill(out, times, dt_ns, record.trace, record.columns, record.first_step,
          STAGE_CODE[record.stage], record.epoch, record.trial, PHASE_CODE[record.phase],
          record.word, record.cycle, record.learning_rate, poses is not None, *rows_of)


class StepRecorder:
    """A session's records into ``sink``: every step's (``steps``) and every trial's, stamped
    with their sim time, ``time_step`` seconds a step; ``hidden_units``: the network's, which
    the sink's step records hold."""

    def __init__(self, sink: StepSink, *, time_step: float, steps: bool = True,
                 hidden_units: int = N_HIDDEN):
        self.sink = sink
        self.steps = steps
        self.hidden_units = hidden_units
        self.dt_ns = int(round(time_step * 1e9))
        self.step_weight, self.trial_weight, self.size = batch_of(sink)
        self.rows = empty_steps(256, hidden_units)
        self.step_times = np.empty(len(self.rows), np.uint64)
        self.trials = empty_trials(16)
        self.trial_times = np.empty(len(self.trials), np.uint64)
        self.n = self.k = 0  # steps, trials held
        self.step_load = self.trial_load = 0  # their weights

    def action(self, record) -> None:
        """One action's steps (learner.records.ActionRecord)."""
        if not (self.steps and record.steps):
            return
        end = self.n + record.steps
        if end > len(self.rows):  # grow, keeping what is held
            grown = empty_steps(max(end, 2 * len(self.rows)), self.hidden_units)
            grown[:self.n] = self.rows[:self.n]
            self.rows, self.step_times = grown, np.resize(self.step_times, len(grown))
        fill(self.rows[self.n:end], self.step_times[self.n:end], self.dt_ns, record)
        self.n = end
        self.step_load += record.steps * self.step_weight
        self._added()

    def trial(self, record) -> None:
        """One trial's score (learner.records.TrialRecord)."""
        if self.k == len(self.trials):
            self.trials = np.concatenate([self.trials, empty_trials(self.k)])
            self.trial_times = np.resize(self.trial_times, len(self.trials))
        values = {"stage": STAGE_CODE[record.stage], "epoch": record.epoch,
                  "trial": record.trial, "word": record.word, "phase": PHASE_CODE[record.phase],
                  "first_step": record.first_step, "n_steps": record.steps,
                  "final_posture_error": record.final_posture_error,
                  "average_posture_error": record.average_posture_error}
        self.trials[self.k] = tuple(values[name] for name in TRIAL_DTYPE.names)
        self.trial_times[self.k] = record.end_step * self.dt_ns
        self.k += 1
        self.trial_load += self.trial_weight
        self._added()

    def _added(self) -> None:
        """A block or trial is in: hand the batch over if it is full."""
        if max(self.step_load, self.trial_load) >= self.size:
            self.flush()

    def flush(self) -> None:
        """Hand over what is held (a full batch, the run's end, or an error's)."""
        if self.n or self.k:
            n, k, self.n, self.k = self.n, self.k, 0, 0
            self.step_load = self.trial_load = 0
            write_batch(self.sink, self.rows[:n], self.step_times[:n], self.trials[:k],
                        self.trial_times[:k])
