"""What one action leaves behind: its trace and the paper's score of it.

An action's per-step values are kept in one preallocated array, the trace, which the
controller writes as it acts (learner/controller.py); at its end the session hands it to its
recorder (learner/records.py), so the hot loop never builds a record per step.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .records import TraceColumns

# The trace: row 0 holds the angles before the first step; row r the record of step r - 1 (the
# angles after it, and the output, target, posture error and hidden activations it computed).
# Columns: demonstrator, imitator, output, target, posture error, hidden
COL_X, COL_Y, COL_OUT, COL_TARGET, COL_PE, COL_HIDDEN = 0, 8, 16, 24, 32, 33


@functools.cache
def trace_columns(hidden_units: int) -> TraceColumns:
    """The layout above, for whoever records a trace of a network of ``hidden_units``."""
    return TraceColumns(COL_X, COL_Y, COL_OUT, COL_TARGET, COL_PE, COL_HIDDEN, hidden_units)


@dataclass
class ActionScore:
    """What the paper measures of one action (section 3)."""

    final: float  # RMS posture error at the last step, rad
    average: float  # RMS posture error averaged over the steps
    final_joint_errors: list[float]  # demonstrator - imitator per joint at the last step

    def success(self, tolerance: float) -> bool:
        """Executed successfully: every joint within ``tolerance`` rad of the demonstrator's
        at the action's last step (the paper does not define success; README)."""
        return all(abs(e) <= tolerance for e in self.final_joint_errors)


@dataclass
class TrialContext:
    stage: str
    epoch: int
    trial: int
    word: str


class ActionBuffer:
    """One action's trace (the layout above)."""

    def __init__(self, steps: int, n_hidden: int):
        self.a = np.zeros((steps + 1, COL_HIDDEN + n_hidden))
        self.n_hidden = n_hidden
        self.steps = steps
        self.columns = trace_columns(n_hidden)

    def column(self, start: int, rows: int, width: int = 8) -> np.ndarray:
        return self.a[1:rows + 1, start:start + width]

    def score(self) -> ActionScore:
        pe = self.a[1:, COL_PE].tolist()
        last = self.a[-1]
        final = last[COL_X:COL_X + 8] - last[COL_Y:COL_Y + 8]
        # a left-to-right sum, as the paper's average has always been computed here
        return ActionScore(pe[-1], sum(pe) / len(pe), final.tolist())
