"""The interface between the experiment runner and whatever keeps its steps.

The runner knows only this protocol, so the MCAP writer, a null sink (``--log off``) and test
sinks are interchangeable, and the learner never imports a file format.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class StepSink(Protocol):
    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        """One block of STEP_DTYPE rows (usually one trial), with each row's sim time in ns."""

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        """One TRIAL_DTYPE row, stamped with the sim time of the trial's last step."""

    def close(self) -> None:
        """Finish the file (summary, index); must be safe to call twice."""


class NullSink:
    """Keeps nothing: what ``--log off`` uses, and the baseline of the logging benchmark."""

    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        pass

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> NullSink:
        return self

    def __exit__(self, *exc) -> None:
        pass
