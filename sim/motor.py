"""The motor interface: 8 network outputs in [-1, 1] to what the joints are told.

Two motors (``sim.motor``): ``TorqueMotor``, the paper as printed (an output is a force), and
``Motor``, the velocity servo that is a departure from it.  One mapping serves both robots
(the demonstrator's programs speak the same 8-output language as the imitator's network), so
what the demonstrator can do, the imitator can copy.
"""

from __future__ import annotations

import numpy as np

from grounding.core.errors import GroundingError

from .body import OUTPUT_KINDS
from .config import SimConfig


class MotorCommandError(GroundingError):
    """A command outside [-1, 1] or not a number: refused before it reaches the physics."""


def checked(output) -> list[float]:
    """The 8 commands as Python floats, refused unless every one is a number in [-1, 1]."""
    out = output if type(output) is list else [float(v) for v in output]
    total = sum(out)  # NaN if any one is NaN, wherever it stands
    if total != total or min(out) < -1.0 or max(out) > 1.0:
        raise MotorCommandError(f"joint commands must be numbers in [-1, 1], got {out}")
    return out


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

    def __init__(self, config: SimConfig, spread: np.ndarray):
        self.spread = [int(i) for i in spread]
        kinds = [OUTPUT_KINDS[i] for i in self.spread]
        scale = per_kind(config, "max_torque")
        self.max_torque = [scale[k] for k in kinds]
        self.damping = [per_kind(config, "joint_damping")[k] for k in kinds]
        self.friction = [config.joint_friction * t for t in self.max_torque]
        self._pairs = list(zip(self.spread, self.max_torque, strict=True))

    def torques(self, output) -> list[float]:
        out = checked(output)
        return [out[i] * t for i, t in self._pairs]


class Motor:
    """Maps outputs to per-joint targets for the driven joints of one robot.

    ``spread`` repeats each output for every URDF joint it drives (wheels: two per side), in the
    order of ``joint_indices``.
    """

    def __init__(self, config: SimConfig, spread: np.ndarray,
                 limits: list[tuple[float, float]]):
        speed = {"shoulder": config.arm_max_speed, "elbow": config.arm_max_speed,
                 "lift": config.lift_max_speed, "wheel": config.wheel_max_speed}
        force = {"shoulder": config.arm_max_force, "elbow": config.arm_max_force,
                 "lift": config.lift_max_force, "wheel": config.wheel_max_force}
        self.spread = [int(i) for i in spread]
        self.max_speed = [speed[OUTPUT_KINDS[i]] for i in self.spread]
        self.forces = [force[OUTPUT_KINDS[i]] for i in self.spread]
        self.deadband = config.deadband
        self.scale = 1.0 / (1.0 - config.deadband)
        self.hold_gain = config.hold_gain
        self.track_gain = config.track_gain
        self.dt = config.time_step
        # Per driven joint, what the hot loop needs, in one tuple; limits are (lower, upper),
        # lower > upper meaning no limit.
        self._joints = [(i, s, lo, hi) for i, s, (lo, hi)
                        in zip(self.spread, self.max_speed, limits, strict=True)]

    def targets(self, output, reference: list[float], moving: list[bool],
                current: list[float]):
        """Velocity targets, position targets and position gains for one control step.

        The servo keeps a reference angle per joint (``reference``, ``moving``: updated in
        place).  A joint commanded outside the deadband moves at a speed that grows from 0 at
        the band's edge to max speed at output 1 (no jump at the edge, so a network's small
        residue on an idle joint cannot kick it into motion), and its
        reference advances by the same amount each step (kept inside the joint's range), which
        the servo tracks with ``track_gain``: so a joint turns by what it was told, whatever
        the load, as a servo with an encoder does (a plain velocity motor lets one wheel of a
        pair slip ahead under a sideways load).  A joint inside the deadband is braked at the
        angle it had when its command went to zero: a velocity motor at zero would let it
        creep under gravity by ~0.01 rad an action.  Plain Python: it runs twice per physics
        step, on 10 numbers.
        """
        out = checked(output)
        band, dt, scale = self.deadband, self.dt, self.scale
        hold, track = self.hold_gain, self.track_gain
        velocity, gains = [], []
        for j, (i, max_speed, lo, hi) in enumerate(self._joints):
            o = out[i]
            if -band < o < band or o == 0.0:
                if moving[j]:
                    reference[j] = current[j]
                    moving[j] = False
                velocity.append(0.0)
                gains.append(hold)
            else:
                if not moving[j]:
                    reference[j] = current[j]
                    moving[j] = True
                # continuous at the band's edge: a residue just past it barely moves
                v = (o - band if o > 0 else o + band) * scale * max_speed
                r = reference[j] + v * dt
                if lo <= hi and not lo < r < hi:
                    # at the end of its range a servo stops and holds there, rather than
                    # pushing on into the joint's stop (which a 4-iteration solver lets give
                    # by up to 0.2 rad when two joints of an arm are at their stops at once)
                    r = lo if r <= lo else hi
                    v = 0.0
                reference[j] = r
                velocity.append(v)
                gains.append(track)
        return velocity, reference, gains
