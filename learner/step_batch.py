"""The records of a chunk's worth of actions, kept where the hot loop makes them and handed to
the sink in one call.

A write_steps and a write_trial call per action, through the sink's checks, the container's
bookkeeping and the record packing, cost 3 % of a logged replication's training thread
(2.9-3.6 %, against 1.6-2.0 % in batches: ``python bench/log_calls.py`` at 10/20/30 epochs,
issue 16).  Here an action's steps are filled straight into preallocated rows
(``ActionBuffer.fill``), its trial record is one row assignment, and the sink sees one call a
batch.  The sink says how large a batch is (``BatchSink.batch``).  The MCAP writer's is its
chunk, counted in its records' bytes, so the batch is handed over at the block or trial where
the writer would have closed a chunk: the file is the same, and a killed run loses no more
than it did.  A sink that takes no batches (the live view, ``grounding talk``'s) is handed
every block and trial as it is made, as it always was.
"""

from __future__ import annotations

import numpy as np

from grounding.logging.schema import TRIAL_DTYPE, empty_steps, empty_trials
from grounding.logging.sink import StepSink, batch_of, write_batch


class StepBatch:
    def __init__(self, sink: StepSink):
        self.sink = sink
        self.step_weight, self.trial_weight, self.size = batch_of(sink)
        self.steps = empty_steps(256)
        self.step_times = np.empty(len(self.steps), np.uint64)
        self.trials = empty_trials(16)
        self.trial_times = np.empty(len(self.trials), np.uint64)
        self.n = self.k = 0  # steps, trials held
        self.weight = 0

    def rows(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` step rows and their log times, to be filled in place; ``added()``
        once they are."""
        end = self.n + n
        if end > len(self.steps):  # grow, keeping what is held
            grown = empty_steps(max(end, 2 * len(self.steps)))
            grown[:self.n] = self.steps[:self.n]
            self.steps, self.step_times = grown, np.resize(self.step_times, len(grown))
        start, self.n = self.n, end
        self.weight += n * self.step_weight
        return self.steps[start:end], self.step_times[start:end]

    def trial(self, values: dict, log_time_ns: int) -> None:
        """One trial's record, by field name."""
        if self.k == len(self.trials):
            self.trials = np.concatenate([self.trials, empty_trials(self.k)])
            self.trial_times = np.resize(self.trial_times, len(self.trials))
        self.trials[self.k] = tuple(values[name] for name in TRIAL_DTYPE.names)
        self.trial_times[self.k] = log_time_ns
        self.k += 1
        self.weight += self.trial_weight
        self.added()

    def added(self) -> None:
        """A block or trial is in: hand the batch over if it is full."""
        if self.weight >= self.size:
            self.flush()

    def flush(self) -> None:
        """Hand over what is held (a full batch, the run's end, or an error's)."""
        if self.n or self.k:
            n, k, self.n, self.k, self.weight = self.n, self.k, 0, 0, 0
            write_batch(self.sink, self.steps[:n], self.step_times[:n], self.trials[:k],
                        self.trial_times[:k])
