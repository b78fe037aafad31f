"""The step backend through pybullet's Python functions: the one that runs anywhere pybullet
does, and the one a live demonstrator needs.

Per step: ``base.between`` (compiled), then ``physics``: the motors told (``motor.send``), the
live demonstrator's changed commands, one physics step (timed by the world's clock) and the
imitator's joints read back; then whatever else is read (the live demonstrator's angles, the
poses when they are kept).  It gives the C-API backend's data to the bit
(tests/test_step_io.py), only slower: pybullet's wrappers parse their arguments and build
Python tuples of the answers.

A step cut off by an error is kept as far as it went.  Before its physics ran (or while the
imitator's joints were read) it is not a step of the action.  A live step cut off after that,
while the demonstrator or a pose was read, did happen: it is kept, its demonstrator angles and
poses unknown (NaN), so the kept steps line up and the error that cut it off is the one raised.
"""

from __future__ import annotations

import math

import numpy as np

from . import base
from .base import ActionRun, Demonstration, Live, Poses


class PythonStepIO(base.StepIO):
    name = "python"

    def physics(self, t: int, live: Live | None, changed: np.ndarray | None) -> None:
        """Step ``t``'s I/O up to the imitator's joints read back (into CURRENT)."""
        w = self.world
        w.send(1)
        if live is not None and changed[t]:
            w.command(0, live.program[t])
        w.step()
        w.read_joints(1)

    def _steps(self, controller, demonstration: Demonstration,
               poses: Poses | None) -> ActionRun:
        w = self.world
        n = demonstration.steps
        rid, oid = w.robots[1], w.objects[1]
        motor, readout, state = w.motor, w.readouts[1], w.motor_state[1]
        y = np.empty(len(readout.start))
        live = demonstration if isinstance(demonstration, Live) else None
        changed = None
        if live is None:
            xs = demonstration.angles
            x = xs[0]
        else:
            program = live.program
            changed = np.ones(n, dtype=bool)  # the demonstrator's commands, sent on change
            changed[1:] = np.any(program[1:] != program[:-1], axis=1)
            x = np.empty(len(y))
            w.read(0, x)
        for t in range(n):
            if not base.between(t, controller, readout, motor, state, x, y):
                return ActionRun(t, refused=True)
            try:
                self.physics(t, live, changed)
            except Exception as e:  # the step did not happen
                return ActionRun(t, error=e)
            if live is None:
                x = xs[t + 1]
                try:
                    if poses is not None:
                        poses.imitator_base[t] = w.pose_tuple(rid)
                        poses.imitator_object[t] = w.pose_tuple(oid)
                except Exception as e:
                    return ActionRun(t, error=e)
                continue
            try:
                w.read(0, x)
                if poses is not None:
                    poses.demonstrator_base[t] = w.pose_tuple(w.robots[0])
                    poses.demonstrator_object[t] = w.pose_tuple(w.objects[0])
                    poses.imitator_base[t] = w.pose_tuple(rid)
                    poses.imitator_object[t] = w.pose_tuple(oid)
            except Exception as e:  # it happened, and was not all read: the rest is unknown
                x[:] = math.nan
                if poses is not None:
                    for rows in (poses.demonstrator_base, poses.demonstrator_object,
                                 poses.imitator_base, poses.imitator_object):
                        rows[t] = math.nan
                base.finish(t + 1, controller, readout, state, x, y)
                return ActionRun(t + 1, error=e)
        base.finish(n, controller, readout, state, x, y)
        return ActionRun(n)
