"""What one action leaves behind: the paper's score of it, and its steps' records.

An action's per-step values are kept in one preallocated array and turned into one block of
step records at its end, so the hot loop never builds a structured row per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grounding.logging.schema import PHASE_CODE, STAGE_CODE, empty_steps

from . import kernels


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
    """One action's per-step values in one preallocated array (learner/kernels.py's layout:
    row 0 the angles before the first step, row r the record of step r - 1), turned into one
    STEP_DTYPE block at the end; a structured-row write per step would cost more than the
    network."""

    def __init__(self, steps: int, n_hidden: int, poses: bool):
        self.a = np.zeros((steps + 1, kernels.COL_HIDDEN + n_hidden))
        self.n_hidden = n_hidden
        self.steps = steps
        # the imitator's base and object poses (x y z qx qy qz qw) step after step, as flat
        # lists (7 floats a step), when logged
        self.poses = poses
        self.base: list[float] = []
        self.object: list[float] = []

    def pose_rows(self, flat, rows: int) -> np.ndarray:
        """The first ``rows`` poses of a flat list (or already an array of rows)."""
        if isinstance(flat, np.ndarray):
            return flat[:rows]
        return np.array(flat[:7 * rows], dtype=np.float64).reshape(rows, 7)

    def column(self, start: int, rows: int, width: int = 8) -> np.ndarray:
        return self.a[1:rows + 1, start:start + width]

    def block(self, rows: int, first_step: int, ctx: TrialContext, phase: str, unit: int,
              cycle: int, lr: float, demonstrator_poses: tuple[np.ndarray, np.ndarray]
              ) -> np.ndarray:
        """The first ``rows`` steps' records; ``demonstrator_poses``: its base and object
        poses per step (rows x 7 each)."""
        b = empty_steps(rows)
        b["step"] = np.arange(first_step, first_step + rows)
        b["stage"] = STAGE_CODE[ctx.stage]
        b["epoch"] = ctx.epoch
        b["trial"] = ctx.trial
        b["trial_step"] = np.arange(rows)
        b["phase"] = PHASE_CODE[phase]
        b["word"] = unit
        b["cycle"] = cycle
        b["demonstrator_angles"] = self.column(kernels.COL_X, rows)
        b["imitator_angles"] = self.column(kernels.COL_Y, rows)
        out, target = self.column(kernels.COL_OUT, rows), self.column(kernels.COL_TARGET, rows)
        b["output"] = out
        b["target"] = target
        b["hidden"] = self.column(kernels.COL_HIDDEN, rows, self.n_hidden)
        b["error"] = target - out
        b["posture_error"] = self.a[1:rows + 1, kernels.COL_PE]
        b["learning_rate"] = lr
        if self.poses:
            base, obj = demonstrator_poses
            b["demonstrator_base_pose"] = base[:rows]
            b["imitator_base_pose"] = self.pose_rows(self.base, rows)
            b["demonstrator_object_pose"] = obj[:rows]
            b["imitator_object_pose"] = self.pose_rows(self.object, rows)
        return b

    def score(self) -> ActionScore:
        pe = self.a[1:, kernels.COL_PE].tolist()
        last = self.a[-1]
        final = last[kernels.COL_X:kernels.COL_X + 8] - last[kernels.COL_Y:kernels.COL_Y + 8]
        # a left-to-right sum, as the paper's average has always been computed here
        return ActionScore(pe[-1], sum(pe) / len(pe), final.tolist())
