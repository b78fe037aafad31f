"""What one action leaves behind: its trace, the paper's score of it, and its steps' records.

An action's per-step values are kept in one preallocated array, the trace, which the
controller writes as it acts (learner/controller.py), and filled into step records at its end
(into the session's batch, learner/step_batch.py), so the hot loop never builds a structured
row per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from grounding.logging.schema import N_HIDDEN, PHASE_CODE, POSE, STAGE_CODE
from grounding.sim.stepio.base import Poses

# The trace: row 0 holds the angles before the first step; row r the record of step r - 1 (the
# angles after it, and the output, target, posture error and hidden activations it computed).
# Columns: demonstrator, imitator, output, target, posture error, hidden
COL_X, COL_Y, COL_OUT, COL_TARGET, COL_PE, COL_HIDDEN = 0, 8, 16, 24, 32, 33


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


# A compiled fill, not nogil: it is short, and a thread that lets go of the GIL waits to get it
# back while the log's chunk thread runs Python.
jit = numba.njit(cache=True)
_NO_POSES_4 = (np.zeros((0, POSE)),) * 4


@jit
def _fill(b, times, dt_ns, a, first_step, stage, epoch, trial, phase, unit, cycle, lr, n_hidden,
          poses,
          demonstrator_base, imitator_base, demonstrator_object, imitator_object) -> None:
    """Row ``i`` of ``b`` (STEP_DTYPE) from row ``i + 1`` of the action's trace ``a``: one pass
    where numpy would take two dozen whole-column assignments.  Each value is rounded to
    float32 once, as numpy's assignment does, and the error is ``target - output`` in float64
    first.  ``times[i]``: the sim time after the row's step, ``dt_ns`` a step."""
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
            r["demonstrator_angles"][j] = row[COL_X + j]
            r["imitator_angles"][j] = row[COL_Y + j]
            r["output"][j] = row[COL_OUT + j]
            r["target"][j] = row[COL_TARGET + j]
            r["error"][j] = row[COL_TARGET + j] - row[COL_OUT + j]
        for j in range(n_hidden):
            r["hidden"][j] = row[COL_HIDDEN + j]
        r["posture_error"] = row[COL_PE]
        r["learning_rate"] = lr
        if poses:
            for k in range(7):
                r["demonstrator_base_pose"][k] = demonstrator_base[i, k]
                r["imitator_base_pose"][k] = imitator_base[i, k]
                r["demonstrator_object_pose"][k] = demonstrator_object[i, k]
                r["imitator_object_pose"][k] = imitator_object[i, k]


class ActionBuffer:
    """One action's trace (the layout above), filled into STEP_DTYPE rows at the end; a
    structured-row write per step would cost more than the network."""

    def __init__(self, steps: int, n_hidden: int):
        self.a = np.zeros((steps + 1, COL_HIDDEN + n_hidden))
        self.n_hidden = n_hidden
        self.steps = steps

    def column(self, start: int, rows: int, width: int = 8) -> np.ndarray:
        return self.a[1:rows + 1, start:start + width]

    def fill(self, out: np.ndarray, times: np.ndarray, dt_ns: int, first_step: int,
             ctx: TrialContext, phase: str, unit: int, cycle: int, lr: float,
             poses: Poses | None) -> None:
        """The records of the first ``len(out)`` steps into ``out`` (STEP_DTYPE rows, e.g. a
        batch's: learner/step_batch.py) and their log times, ``dt_ns`` a step, into
        ``times``; ``poses``: both robots' poses per step, if they are logged."""
        if self.n_hidden != N_HIDDEN:
            raise ValueError(f"a step record holds {N_HIDDEN} hidden units, not {self.n_hidden}")
        rows = out.shape[0]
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
        _fill(out, times, dt_ns, self.a, first_step, STAGE_CODE[ctx.stage], ctx.epoch,
              ctx.trial, PHASE_CODE[phase], unit, cycle, lr, self.n_hidden, poses is not None,
              *rows_of)

    def score(self) -> ActionScore:
        pe = self.a[1:, COL_PE].tolist()
        last = self.a[-1]
        final = last[COL_X:COL_X + 8] - last[COL_Y:COL_Y + 8]
        # a left-to-right sum, as the paper's average has always been computed here
        return ActionScore(pe[-1], sum(pe) / len(pe), final.tolist())
