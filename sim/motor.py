"""The motors: 8 network outputs in [-1, 1] to what the joints are told.

Two motors (``sim.motor``): ``TorqueMotor``, the paper as printed (an output is a force), and
``ServoMotor``, the velocity servo that is a departure from it.  ``MOTORS`` is where the
config's word becomes one of them, once, when the world is built; from there on each motor
says for itself what it needs of the engine, how its joints are set up, what its commands are
(``command``, the compiled arithmetic of sim/kernels.py), how they reach pybullet (``send``)
and what a demonstrator's program is under it (``program``).  One mapping serves both robots
(the demonstrator's programs speak the same 8-output language as the imitator's network), so
what the demonstrator can do, the imitator can copy.

A motor is a typed record (sim/compiled.py): its constants as named fields, which a step
backend's compiled loop reads where it calls ``command``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pybullet as p

from grounding.config.sim import SimConfig
from grounding.core.errors import GroundingError

from . import kernels, programs, torque_joints
from .body import OUTPUT_KINDS, per_kind
from .compiled import compiled_methods
from .demonstrator import combined_program


class MotorCommandError(GroundingError):
    """A command outside [-1, 1] or not a number: refused before it reaches the physics."""


def command_error(output) -> MotorCommandError:
    values = np.asarray(output, dtype=np.float64).tolist()  # pragma: no mutate (message text)
    return MotorCommandError(f"joint commands must be numbers in [-1, 1], got {values}")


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


class TorqueMotor(NamedTuple):
    """Section 2.2 as printed: an output is the force on its joint, output * max torque.

    Nothing else: no hold, no stop of its own (the engine's joint limits stop a joint), no
    deadband.  pybullet applies a TORQUE_CONTROL torque for one step only, so the torques are
    sent before every physics step.  ``spread`` repeats each output for every URDF joint it
    drives (wheels: two per side), in the order of the world's driven joints.
    """

    spread: np.ndarray  # int64, per driven joint its output
    table: np.ndarray  # sim/kernels.py's (4, joints) constants
    damping: np.ndarray  # per driven joint, N m s / rad
    friction: np.ndarray  # per driven joint, the dry friction of its freed motor, N m


    @classmethod
    def build(cls, config: SimConfig, spread, limits: list[tuple[float, float]]) -> TorqueMotor:
        spread = np.asarray(spread, dtype=np.int64)
        kinds = [OUTPUT_KINDS[i] for i in spread]
        scale = per_kind(config, "max_torque")
        return cls(spread, _table(spread, limits, max_torque=[scale[k] for k in kinds]),
                   np.array([per_kind(config, "joint_damping")[k] for k in kinds]),
                   np.array([config.joint_friction * scale[k] for k in kinds]))

    @staticmethod
    def engine(config: SimConfig) -> dict:
        """pybullet's engine parameters: nothing holds a joint but the solver, and the
        engine's stops hold a pressed joint only without split impulse."""
        return {"numSolverIterations": config.torque_solver_iterations, "useSplitImpulse": 0}

    def prepare(self, client: int, rid: int, driven: list[int], names: dict[str, int],
                config: SimConfig) -> None:
        """The robot's joints freed of the engine's motors, and its wheels chained."""
        torque_joints.free(client, rid, driven, self.damping.tolist(), self.friction.tolist())
        if config.wheel_chain:
            torque_joints.chain_wheels(client, rid, names, config.wheel_axle)

    def command(self, output, state) -> bool:
        """The driven joints' torques for ``output`` into ``state``'s TORQUE row; False,
        changing nothing, if a command is not a number in [-1, 1]."""
        return kernels.torques(output, self.spread, self.table, state)

    def send(self, client: int, rid: int, joints: list[int], state: np.ndarray) -> None:
        """What ``state`` says, to the robot's motors through pybullet's Python API."""
        p.setJointMotorControlArray(rid, joints, p.TORQUE_CONTROL,
                                    forces=state[kernels.TORQUE].tolist(), physicsClientId=client)

    def program(self, world, basic_words: list[str], steps: int) -> np.ndarray:
        """A demonstrator's program: forces derived from the word's movement (sim/programs.py)."""
        return programs.derived_program(world, basic_words, steps)


class ServoMotor(NamedTuple):
    """The velocity servo (a departure from section 2.2's force): outputs to per-joint targets
    for the driven joints of one robot (``command`` says how)."""

    spread: np.ndarray  # int64, per driven joint its output
    table: np.ndarray  # sim/kernels.py's (4, joints) constants
    forces: np.ndarray  # per driven joint, the most the servo may push with, N m
    velocity_gains: np.ndarray  # per driven joint, pybullet's velocity gain
    deadband: float
    scale: float  # 1 / (1 - deadband): output 1 is max speed
    dt: float  # the physics step, s
    hold_gain: float
    track_gain: float


    @classmethod
    def build(cls, config: SimConfig, spread, limits: list[tuple[float, float]]) -> ServoMotor:
        spread = np.asarray(spread, dtype=np.int64)
        kinds = [OUTPUT_KINDS[i] for i in spread]
        speed, force = per_kind(config, "max_speed"), per_kind(config, "max_force")
        return cls(spread, _table(spread, limits, max_speed=[speed[k] for k in kinds]),
                   np.array([force[k] for k in kinds], dtype=np.float64),
                   np.ones(spread.size), config.deadband, 1.0 / (1.0 - config.deadband),
                   config.time_step, config.hold_gain, config.track_gain)

    @staticmethod
    def engine(config: SimConfig) -> dict:
        return {"numSolverIterations": config.solver_iterations}

    def prepare(self, client: int, rid: int, driven: list[int], names: dict[str, int],
                config: SimConfig) -> None:
        """Nothing: pybullet's own position and velocity motors are the servo's."""

    def command(self, output, state) -> bool:
        """Velocity targets, reference angles (the position targets) and position gains for
        one control step, into ``state`` (sim/kernels.py rows); False, changing nothing, if a
        command is not a number in [-1, 1].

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
        return kernels.servo_targets(output, self.spread, self.table, self.deadband,
                                     self.scale, self.dt, self.hold_gain, self.track_gain, state)

    def send(self, client: int, rid: int, joints: list[int], state: np.ndarray) -> None:
        p.setJointMotorControlArray(rid, joints, p.POSITION_CONTROL,
                                    targetPositions=state[kernels.REFERENCE].tolist(),
                                    targetVelocities=state[kernels.VELOCITY].tolist(),
                                    positionGains=state[kernels.GAINS].tolist(),
                                    velocityGains=self.velocity_gains.tolist(),
                                    forces=self.forces.tolist(), physicsClientId=client)

    def program(self, world, basic_words: list[str], steps: int) -> np.ndarray:
        """A demonstrator's program: the basic words' half-sine pushes (sim/demonstrator.py)."""
        return combined_program(basic_words, steps, world.config)


for _motor in (TorqueMotor, ServoMotor):
    compiled_methods(_motor, "command")

Motor = TorqueMotor | ServoMotor
# sim.motor's values, each the motor it names: the one place the config's word is read
MOTORS: dict[str, type[TorqueMotor] | type[ServoMotor]] = {"torque": TorqueMotor,
                                                          "servo": ServoMotor}


def command(motor: Motor, output, state: np.ndarray) -> None:
    """``motor``'s command for ``output`` into ``state``, from Python; MotorCommandError if it
    is refused."""
    if not motor.command(np.asarray(output, dtype=np.float64), state):
        raise command_error(output)
