"""The interface between the experiment runner and whatever keeps its steps.

The runner knows only this protocol, so the MCAP writer, a null sink (``--log off``) and test
sinks are interchangeable, and the learner never imports a file format.

A sink may also take a whole batch of steps and trials in one call (``BatchSink``): the MCAP
writer does, because a call per action costs more Python than the records themselves.
``write_batch`` gives any sink a batch, as one call or, for a sink without the method, as the
write_steps and write_trial calls it stands for, in the same order.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

# The batch of a sink that takes none: every block and trial handed over as it is made.
UNBATCHED = (0, 0, 0)


class StepSink(Protocol):
    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        """One block of STEP_DTYPE rows (usually one trial), with each row's sim time in ns.
        The arrays are the caller's, reused once the call returns: copy what you keep."""

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        """One TRIAL_DTYPE row, stamped with the sim time of the trial's last step."""

    def close(self) -> None:
        """Finish the file (summary, index); must be safe to call twice."""


class BatchSink(StepSink, Protocol):
    # (a step's weight, a trial's, the batch's): the caller hands its batch over at the
    # block or trial that brings the steps' weight or the trials' weight it holds to the
    # batch's.  The MCAP writer's weights are its records' bytes and its batch is a chunk
    # (a channel's: steps and trials have chunks of their own), so the batch is handed over
    # where the open chunks would have been closed: the same file, and a crash loses no more.
    batch: tuple[int, int, int]

    def write_batch(self, steps: np.ndarray, step_times: np.ndarray, trials: np.ndarray,
                    trial_times: np.ndarray) -> None:
        """Steps and trials, each block in log-time order, as if each trial had been
        written after the steps logged at or before its time."""


def batch_of(sink: StepSink) -> tuple[int, int, int]:
    """``sink``'s batch (BatchSink), or UNBATCHED."""
    return getattr(sink, "batch", UNBATCHED)


def write_batch(sink: StepSink, steps: np.ndarray, step_times: np.ndarray,
                trials: np.ndarray, trial_times: np.ndarray) -> None:
    """A batch into ``sink``: one call if it takes batches, else its steps up to each trial,
    that trial, and so on (the calls the batch stands for)."""
    batch = getattr(sink, "write_batch", None)
    if batch is not None:
        batch(steps, step_times, trials, trial_times)
        return
    cuts = np.searchsorted(step_times, trial_times, side="right")
    start = 0
    for trial, time, cut in zip(trials, trial_times.tolist(), cuts.tolist(), strict=True):
        if cut > start:
            sink.write_steps(steps[start:cut], step_times[start:cut])
            start = cut
        sink.write_trial(trial, time)
    if len(steps) > start:
        sink.write_steps(steps[start:], step_times[start:])


class NullSink:
    """Keeps nothing: what ``--log off`` uses, and the baseline of the logging benchmark."""

    batch = (1, 1, 1 << 12)

    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        pass

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        pass

    def write_batch(self, steps: np.ndarray, step_times: np.ndarray, trials: np.ndarray,
                    trial_times: np.ndarray) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> NullSink:
        return self

    def __exit__(self, *exc) -> None:
        pass
