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
        self.spread = spread
        self.max_speed = np.array([speed[OUTPUT_KINDS[i]] for i in spread])
        self.forces = [force[OUTPUT_KINDS[i]] for i in spread]
        self.deadband = config.deadband

        self.hold_gain = config.hold_gain

    def targets(self, output: np.ndarray, hold: np.ndarray, current: np.ndarray):
        """Velocity targets, position targets and position gains for one control step.

        A joint whose command is outside the deadband follows the commanded speed (position
        gain 0).  A joint inside it is held, as a servo with its brake on, at the angle it had
        when its command went to zero (``hold``, updated in place): pure velocity motors at
        zero let a joint creep under gravity and solver slack by ~0.01 rad an action.
        """
        output = np.asarray(output, dtype=np.float64)
        lo, hi = output.min(), output.max()
        if not (lo >= -1.0 and hi <= 1.0):  # also false for NaN
            raise MotorCommandError(
                f"joint commands must be numbers in [-1, 1], got {output.tolist()}")
        o = output[self.spread]
        idle = np.abs(o) < self.deadband if self.deadband > 0 else o == 0.0
        moving = ~idle
        hold[moving] = current[moving]
        velocity = np.where(idle, 0.0, o * self.max_speed)
        gains = np.where(idle, self.hold_gain, 0.0)
        return velocity.tolist(), hold.tolist(), gains.tolist()
