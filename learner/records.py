"""What a session emits for whoever records it: each action's steps and each trial's score.

Recording stands beside learning: a ``Session`` hands every action's trace and every trial's
score to its ``Recorder``, which the experiment (or the operator) wires to a log
(logging/step_records.py turns them into /step and /trial records), a live view or nothing.
The learner knows no file format: a record names its values and says where in the trace each
of them lies (``TraceColumns``), and the recorder writes what it is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol


class TraceColumns(NamedTuple):
    """Where an action's trace (learner/action.py) holds each value of a step: the first
    column of each, and how many hidden activations there are."""

    demonstrator_angles: int
    imitator_angles: int
    output: int
    target: int
    posture_error: int
    hidden: int
    hidden_units: int


@dataclass(frozen=True)
class ActionRecord:
    """The first ``steps`` steps of one action: rows 1..steps of ``trace`` (row r the step
    r - 1's), numbered from ``first_step``; ``poses``: both robots' poses per step
    (sim/stepio/base.py Poses), None where they were not read."""

    trace: Any  # (steps + 1, columns) float64
    columns: TraceColumns
    steps: int
    first_step: int
    stage: str
    epoch: int
    trial: int
    phase: str
    word: int  # the input unit of the word heard
    cycle: int
    learning_rate: float
    poses: Any


@dataclass(frozen=True)
class TrialRecord:
    """One trial's score, logged at the end of its last step (``end_step``)."""

    stage: str
    epoch: int
    trial: int
    word: int
    phase: str
    first_step: int
    steps: int
    final_posture_error: float
    average_posture_error: float

    @property
    def end_step(self) -> int:
        return self.first_step + self.steps


class Recorder(Protocol):
    """Whoever keeps a session's records.  ``steps``: it keeps every step's record (else the
    session neither reads the poses nor makes the records of its steps)."""

    steps: bool

    def action(self, record: ActionRecord) -> None:
        """One action's steps; the trace is the session's, reused once this returns."""

    def trial(self, record: TrialRecord) -> None: ...

    def flush(self) -> None:
        """Hand on whatever is held (the session is ending, or an error ended it)."""


class NoRecorder:
    """Keeps nothing."""

    steps = False

    def action(self, record: ActionRecord) -> None:
        pass

    def trial(self, record: TrialRecord) -> None:
        pass

    def flush(self) -> None:
        pass
