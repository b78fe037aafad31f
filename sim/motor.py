"""The motor interface: 8 network outputs in [-1, 1] to what the joints are told.

Two motors (``sim.motor``): ``TorqueMotor``, the paper as printed (an output is a force), and
``Motor``, the velocity servo that is a departure from it.  One mapping serves both robots
(the demonstrator's programs speak the same 8-output language as the imitator's network), so
what the demonstrator can do, the imitator can copy.
"""

from __future__ import annotations

import numpy as np

from grounding.core.errors import GroundingError

from . import kernels
from .body import OUTPUT_KINDS
from .config import SimConfig


class MotorCommandError(GroundingError):
    """A command outside [-1, 1] or not a number: refused before it reaches the physics."""


def per_kind(config: SimConfig, suffix: str) -> dict[str, float]:
    """A per-kind SimConfig value (``arm_`` serves both arm joints) keyed by OUTPUT_KINDS."""
    arm = getattr(config, f"arm_{suffix}")
    return {"shoulder": arm, "elbow": arm, "lift": getattr(config, f"lift_{suffix}"),
            "wheel": getattr(config, f"wheel_{suffix}")}


class TorqueMotor:
    """Section 2.2 as printed: an output is the force on its joint, output * max torque.

    Nothing else: no hold, no stop of its own (the engine's joint limits stop a joint), no
    deadband.  pybullet applies a TORQUE_CONTROL torque for one step only, so the world sends
    the torques at every physics step.
    """

    kind = "torque"

    def __init__(self, config: SimConfig, spread: np.ndarray,
                 limits: list[tuple[float, float]]):
        self.spread = np.asarray(spread, dtype=np.int64)
        kinds = [OUTPUT_KINDS[i] for i in self.spread]
        scale = per_kind(config, "max_torque")
        self.table = _table(self.spread, limits, max_torque=[scale[k] for k in kinds])
        self.damping = [per_kind(config, "joint_damping")[k] for k in kinds]
        self.friction = [config.joint_friction * scale[k] for k in kinds]
        # the servo's constants, unused (the compiled loop takes one argument list for both)
        self.deadband = self.scale = self.dt = self.hold_gain = self.track_gain = 0.0

    def torques(self, output, state: np.ndarray) -> None:
        """The driven joints' torques for ``output``, into ``state``'s TORQUE row."""
        if not kernels.torques(np.asarray(output, dtype=np.float64), self.spread, self.table,
                               state):
            raise command_error(output)


def _table(spread: np.ndarray, limits: list[tuple[float, float]], max_speed=None,
           max_torque=None) -> np.ndarray:
    """The (4, joints) constants table of sim/kernels.py."""
    table = np.zeros((kernels.TABLE_ROWS, spread.size))
    table[kernels.LOWER] = [lo for lo, _ in limits]
    table[kernels.UPPER] = [hi for _, hi in limits]
    if max_speed is not None:
        table[kernels.MAX_SPEED] = max_speed
    if max_torque is not None:
        table[kernels.MAX_TORQUE] = max_torque
    return table


def command_error(output) -> MotorCommandError:
    values = np.asarray(output, dtype=np.float64).tolist()  # pragma: no mutate (message text)
    return MotorCommandError(f"joint commands must be numbers in [-1, 1], got {values}")


class Motor:
    """The velocity servo (a departure from section 2.2's force): outputs to per-joint targets
    for the driven joints of one robot.

    ``spread`` repeats each output for every URDF joint it drives (wheels: two per side), in the
    order of the world's driven joints.
    """

    kind = "servo"

    def __init__(self, config: SimConfig, spread: np.ndarray,
                 limits: list[tuple[float, float]]):
        speed = {"shoulder": config.arm_max_speed, "elbow": config.arm_max_speed,
                 "lift": config.lift_max_speed, "wheel": config.wheel_max_speed}
        force = {"shoulder": config.arm_max_force, "elbow": config.arm_max_force,
                 "lift": config.lift_max_force, "wheel": config.wheel_max_force}
        self.spread = np.asarray(spread, dtype=np.int64)
        self.table = _table(self.spread, limits,
                            max_speed=[speed[OUTPUT_KINDS[i]] for i in self.spread])
        self.forces = [force[OUTPUT_KINDS[i]] for i in self.spread]
        self.deadband = config.deadband
        self.scale = 1.0 / (1.0 - config.deadband)
        self.hold_gain = config.hold_gain
        self.track_gain = config.track_gain
        self.dt = config.time_step

    def targets(self, output, state: np.ndarray) -> None:
        """Velocity targets, reference angles (the position targets) and position gains for
        one control step, into ``state`` (sim/kernels.py rows).

        The servo keeps a reference angle per joint (REFERENCE, MOVING).  A joint commanded
        outside the deadband moves at a speed that grows from 0 at the band's edge to max speed
        at output 1 (no jump at the edge, so a network's small residue on an idle joint cannot
        kick it into motion), and its reference advances by the same amount each step (kept
        inside the joint's range), which the servo tracks with ``track_gain``: so a joint turns
        by what it was told, whatever the load, as a servo with an encoder does (a plain
        velocity motor lets one wheel of a pair slip ahead under a sideways load).  A joint
        inside the deadband is braked at the angle it had when its command went to zero: a
        velocity motor at zero would let it creep under gravity by ~0.01 rad an action.  At the
        end of its range a servo stops and holds there, rather than pushing on into the joint's
        stop (which a 4-iteration solver lets give by up to 0.2 rad when two joints of an arm
        are at their stops at once).
        """
        if not kernels.servo_targets(np.asarray(output, dtype=np.float64), self.spread,
                                     self.table, self.deadband, self.scale, self.dt,
                                     self.hold_gain, self.track_gain, state):
            raise command_error(output)
