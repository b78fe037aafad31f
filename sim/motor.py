"""The motor interface: 8 network outputs in [-1, 1] to joint velocity targets.

One vectorised mapping serves both robots (the demonstrator's programs speak the same 8-output
language as the imitator's network), so what the demonstrator can do, the imitator can copy.
"""

from __future__ import annotations

import numpy as np

from .body import OUTPUT_KINDS
from .config import SimConfig


class MotorCommandError(ValueError):
    """A command outside [-1, 1] or not a number: refused before it reaches the physics."""


class Motor:
    """Maps outputs to per-joint targets for the driven joints of one robot.

    ``spread`` repeats each output for every URDF joint it drives (wheels: two per side), in the
    order of ``joint_indices``.
    """

    def __init__(self, config: SimConfig, spread: np.ndarray):
        speed = {"shoulder": config.arm_max_speed, "elbow": config.arm_max_speed,
                 "lift": config.lift_max_speed, "wheel": config.wheel_max_speed}
        force = {"shoulder": config.arm_max_force, "elbow": config.arm_max_force,
                 "lift": config.lift_max_force, "wheel": config.wheel_max_force}
        self.spread = [int(i) for i in spread]
        self.max_speed = [speed[OUTPUT_KINDS[i]] for i in self.spread]
        self.forces = [force[OUTPUT_KINDS[i]] for i in self.spread]
        self.deadband = config.deadband
        self.hold_gain = config.hold_gain

    def targets(self, output, hold: list[float], current: list[float]):
        """Velocity targets, position targets and position gains for one control step.

        A joint whose command is outside the deadband follows the commanded speed (position
        gain 0).  A joint inside it is held, as a servo with its brake on, at the angle it had
        when its command went to zero (``hold``, updated in place): pure velocity motors at
        zero let a joint creep under gravity and solver slack by ~0.01 rad an action.
        Plain Python: this runs twice per physics step, on 10 numbers.
        """
        out = [float(v) for v in output]
        if not (min(out) >= -1.0 and max(out) <= 1.0):  # also false for NaN
            raise MotorCommandError(f"joint commands must be numbers in [-1, 1], got {out}")
        band, gain = self.deadband, self.hold_gain
        velocity, gains = [], []
        for j, i in enumerate(self.spread):
            o = out[i]
            if -band < o < band or o == 0.0:
                velocity.append(0.0)
                gains.append(gain)
            else:
                hold[j] = current[j]
                velocity.append(o * self.max_speed[j])
                gains.append(0.0)
        return velocity, hold, gains
