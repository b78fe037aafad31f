"""One pybullet world: the demonstrator and the imitator side by side, each with its object.

Every action starts from an exact reset (section 2.3.1: "the robot always starts from a default
position"), so that an action's trajectory depends on its commands alone: the same commands
give the same trajectory bit for bit, in a fresh client, after any number of earlier actions,
and in another process.
"""

from __future__ import annotations

import os
import tempfile
from typing import NamedTuple

import numpy as np
import pybullet as p

from grounding.config.sim import SimConfig
from grounding.core.errors import GroundingError

from . import kernels, physics_clock
from .body import JOINTS, OUTPUT_JOINTS, PAPER_BODY, BodySpec, default_posture
from .motor import MOTORS, Motor, command
from .stepio.choice import open_step_io
from .urdf import UrdfOptions, robot_urdf

ROLES = ("demonstrator", "imitator")


class Readout(NamedTuple):
    """How a robot's 8 angles are read from its driven joints' positions (sim/kernels.py
    readout): per output, its first and last driven joint, and its angle at the action's
    start (a wheel side's; 0 for the others), which ``World.reset`` sets."""

    first: np.ndarray  # int64
    second: np.ndarray  # int64
    start: np.ndarray


class DisplayError(GroundingError):
    """The GUI was asked for where no display exists."""


class World:
    """``announce``: what is told a note of the world's making (sim/stepio/choice.py: why it
    does not step through pybullet's C API, where it wanted to); None: stderr, once."""

    def __init__(self, config: SimConfig | None = None, body: BodySpec = PAPER_BODY,
                 gui: bool = False, announce=None):
        self.config = config = config or SimConfig()
        self.body = body
        if gui and not os.environ.get("DISPLAY"):
            raise DisplayError("the GUI needs a display, and DISPLAY is not set "
                               "(run without --gui, or under xvfb-run)")
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise DisplayError("pybullet could not open its GUI window")
        self.urdf = robot_urdf(body, UrdfOptions(wheel_collision=config.wheel_collision))
        self._model = None
        # every physics step this world takes, and its time (sim/physics_clock.py)
        self.clock = physics_clock.new_clock()
        self._build()
        # how an action's steps run here (sim/stepio/), decided once
        self.step_io = open_step_io(self, *([announce] if announce else []))

    # ------------------------------------------------------------------ setup
    def _build(self) -> None:
        c, cfg = self.client, self.config
        p.resetSimulation(physicsClientId=c)
        motor = MOTORS[cfg.motor]  # the one place sim.motor is read
        p.setPhysicsEngineParameter(fixedTimeStep=cfg.time_step, deterministicOverlappingPairs=1,
                                    **motor.engine(cfg), physicsClientId=c)
        p.setGravity(0, 0, cfg.gravity, physicsClientId=c)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        self.ground = p.createMultiBody(0, plane, physicsClientId=c)
        p.changeDynamics(self.ground, -1, lateralFriction=cfg.ground_friction,
                         physicsClientId=c)

        with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
            f.write(self.urdf)
            urdf_path = f.name
        try:
            self.robots = []
            self.start_positions = []
            for k in range(2):
                y = (0.5 - k) * cfg.robot_spacing  # demonstrator at +y, imitator at -y
                pos = (0.0, y, self.body.base_height_above_ground)
                # (URDF_MERGE_FIXED_LINKS, torso into base, would save 2 % of a step, but
                # then a restore after a grasp is no longer exact.)
                rid = p.loadURDF(urdf_path, pos, (0, 0, 0, 1), useFixedBase=False,
                                 flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
                self.robots.append(rid)
                self.start_positions.append(pos)
        finally:
            os.unlink(urdf_path)

        names = {p.getJointInfo(self.robots[0], j, physicsClientId=c)[1].decode(): j
                 for j in range(p.getNumJoints(self.robots[0], physicsClientId=c))}
        self.joint_index = {info.name: names[info.name] for info in JOINTS}
        # Driven joints in output order, each output spread over the joints it drives.
        self.driven = [names[n] for group in OUTPUT_JOINTS for n in group]
        spread = np.array([i for i, group in enumerate(OUTPUT_JOINTS) for _ in group])
        limits = []
        for j in self.driven:
            info = p.getJointInfo(self.robots[0], j, physicsClientId=c)
            limits.append((info[8], info[9]))
        # Per output, its joints' (lower, upper) range; lower > upper: no limit (wheels).
        self.output_limits = [limits[list(spread).index(i)] for i in range(len(OUTPUT_JOINTS))]
        self.motor: Motor = motor.build(cfg, spread, limits)
        # Reading the 8 angles: per output, the mean of its (one or two) driven-joint columns,
        # as a pair of columns ((q + q) / 2 is q exactly; sim/kernels.py readout).
        columns = [[c for c, o in enumerate(spread) if o == out]
                   for out in range(len(OUTPUT_JOINTS))]
        assert all(len(c) <= 2 for c in columns)
        self._wheel_outputs = [i for i, g in enumerate(OUTPUT_JOINTS) if g[0].startswith("wheel")]
        first, second = (np.array(ends, dtype=np.int64) for ends in
                         ([c[0] for c in columns], [c[-1] for c in columns]))
        # Per robot, its motor state (sim/kernels.py rows: the servo's reference and memory,
        # the joints' positions at the last readout, what the motors were last told) and its
        # readout.
        self.motor_state = [np.zeros((kernels.STATE_ROWS, len(self.driven))) for _ in range(2)]
        self.readouts = [Readout(first, second, np.zeros(len(OUTPUT_JOINTS))) for _ in range(2)]
        self.undriven = [names[n] for n in ("torso_neck", "neck_head")]
        for rid in self.robots:
            for j in range(p.getNumJoints(rid, physicsClientId=c)):
                p.changeDynamics(rid, j, linearDamping=0, angularDamping=0,
                                 physicsClientId=c)
            for wheel in (n for n in names if n.startswith("wheel")):
                p.changeDynamics(rid, names[wheel], lateralFriction=cfg.wheel_friction,
                                 physicsClientId=c)
            self.motor.prepare(c, rid, self.driven, names, cfg)

        sx, sy, sz = cfg.object_size
        box = p.createCollisionShape(p.GEOM_BOX, halfExtents=(sx / 2, sy / 2, sz / 2),
                                     physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=(sx / 2, sy / 2, sz / 2),
                                  rgbaColor=(0.85, 0.3, 0.25, 1), physicsClientId=c)
        self.objects = []
        self.object_starts = []
        for pos in self.start_positions:
            opos = (pos[0] + cfg.object_distance, pos[1], sz / 2)
            # (useMaximalCoordinates would save 2 % of a step, but then restores are not
            # exact.)
            oid = p.createMultiBody(cfg.object_mass, box, vis, opos, physicsClientId=c)
            p.changeDynamics(oid, -1, lateralFriction=cfg.object_friction, physicsClientId=c)
            self.objects.append(oid)
            self.object_starts.append(opos)
        self._pose_bodies = (self.robots[0], self.robots[1], self.objects[0], self.objects[1])
        self._posture = default_posture(self.body)
        self._state = None
        self._paused: list[int] = []
        self._settle()
        # Restoring this one state makes every later reset exact, contact caches included, so
        # an action never depends on the ones before it.
        self._state = p.saveState(physicsClientId=c)
        self.reset()

    def body_model(self):
        """The robot's rigid-body model (sim/dynamics.py), made when first asked for."""
        if self._model is None:
            from .dynamics import BodyModel
            self._model = BodyModel(self.urdf, self.config.gravity)
        return self._model

    def _settle(self) -> None:
        """Let the robots sink onto their wheels, then put the joints back at the posture.

        Starting every action from a body that has already come to rest on the floor is what
        keeps an idle robot idle: without it the first steps of each action roll the wheels a
        few millimetres while the contacts settle.
        """
        c = self.client
        self.reset()
        for _ in range(self.config.settle_steps):
            self.step()
        for rid in self.robots:
            pos, orn = p.getBasePositionAndOrientation(rid, physicsClientId=c)
            p.resetBasePositionAndOrientation(rid, pos, orn, physicsClientId=c)
            p.resetBaseVelocity(rid, (0, 0, 0), (0, 0, 0), physicsClientId=c)
            for info in JOINTS:
                p.resetJointState(rid, self.joint_index[info.name],
                                  self._posture.get(info.name, 0.0), 0.0, physicsClientId=c)
        for oid in self.objects:
            pos, orn = p.getBasePositionAndOrientation(oid, physicsClientId=c)
            p.resetBasePositionAndOrientation(oid, pos, orn, physicsClientId=c)
            p.resetBaseVelocity(oid, (0, 0, 0), (0, 0, 0), physicsClientId=c)

    # ------------------------------------------------------------------ per action
    def reset(self) -> None:
        """Both robots and objects back to their start pose, default posture, at rest."""
        c = self.client
        if self._state is not None:
            if self._paused:
                # A woken body's colliders stay asleep until the end of the next step, and a
                # restore does not touch them; one throwaway step makes them active again,
                # and the restore then puts everything back as it was.  (Skipping it for a
                # body paused again at once keeps a servo run's data, but not a torque one's.)
                for body in self._paused:
                    p.changeDynamics(body, -1, activationState=_AWAKE, physicsClientId=c)
                self.step()
                self._paused = []
            p.restoreState(self._state, physicsClientId=c)
        else:
            for rid, pos in zip(self.robots, self.start_positions, strict=True):
                p.resetBasePositionAndOrientation(rid, pos, (0, 0, 0, 1), physicsClientId=c)
                p.resetBaseVelocity(rid, (0, 0, 0), (0, 0, 0), physicsClientId=c)
                for info in JOINTS:
                    p.resetJointState(rid, self.joint_index[info.name],
                                      self._posture.get(info.name, 0.0), 0.0,
                                      physicsClientId=c)
            for oid, pos in zip(self.objects, self.object_starts, strict=True):
                p.resetBasePositionAndOrientation(oid, pos, (0, 0, 0, 1), physicsClientId=c)
                p.resetBaseVelocity(oid, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        for rid in self.robots:
            p.setJointMotorControlArray(rid, self.undriven, p.POSITION_CONTROL,
                                        targetPositions=[0.0, 0.0],
                                        forces=[self.config.hold_force] * 2,
                                        physicsClientId=c)
        for role, rid in enumerate(self.robots):
            state = self.motor_state[role]
            state[:] = 0.0
            state[kernels.CURRENT] = self._joint_positions(rid)
            state[kernels.REFERENCE] = state[kernels.CURRENT]
            self.command(role, np.zeros(len(OUTPUT_JOINTS)))
            first, second, start = self.readouts[role]
            start[:] = 0.0
            angles = np.empty(len(OUTPUT_JOINTS))
            kernels.readout(state[kernels.CURRENT], first, second, start, angles)
            for i in self._wheel_outputs:
                start[i] = angles[i]

    def command(self, role: int, output: np.ndarray) -> None:
        """Set one robot's 8 motor commands; they act from the next physics step on.

        Uses the joint positions of the last readout (``angles``), which the
        control loop takes every step anyway.  A torque lasts one physics step: send it
        before every step.
        """
        command(self.motor, output, self.motor_state[role])
        self.send(role)

    def send(self, role: int) -> None:
        """Pass what robot ``role``'s motor state says to its joints' motors."""
        self.motor.send(self.client, self.robots[role], self.driven, self.motor_state[role])

    def step(self) -> None:
        physics_clock.timed_step(self.clock, p.stepSimulation, self.client)

    def pause(self, role: int) -> None:
        """Put one robot and its object to sleep until the next reset.

        The solver then skips them, which halves the physics of a step, and leaves the other
        robot alone in it (see sim/perform.py: alone, a robot's trajectory depends on its own
        commands only).
        """
        for body in (self.robots[role], self.objects[role]):
            p.changeDynamics(body, -1, activationState=_ASLEEP, physicsClientId=self.client)
            self._paused.append(body)

    # ------------------------------------------------------------------ readout
    def _joint_positions(self, rid: int) -> list[float]:
        return [s[0] for s in p.getJointStates(rid, self.driven, physicsClientId=self.client)]

    def read_joints(self, role: int) -> None:
        """The driven joints' positions into the motor state's CURRENT row: what ``command``
        uses for its holds, and the readout's input, so the loop reads each robot once a
        step."""
        self.motor_state[role][kernels.CURRENT] = self._joint_positions(self.robots[role])

    def read(self, role: int, angles: np.ndarray) -> None:
        """The 8 driven angles in output order, into ``angles``; a wheel side's angle counts
        from the reset."""
        self.read_joints(role)
        first, second, start = self.readouts[role]
        kernels.readout(self.motor_state[role][kernels.CURRENT], first, second, start, angles)

    def angles_list(self, role: int) -> list[float]:
        angles = np.empty(len(OUTPUT_JOINTS))
        self.read(role, angles)
        return angles.tolist()

    def angles(self, role: int) -> np.ndarray:
        return np.array(self.angles_list(role))

    def all_angles(self, role: int) -> dict[str, float]:
        """All 12 joint angles by URDF joint name (wheels: absolute)."""
        rid = self.robots[role]
        return {info.name: p.getJointState(rid, self.joint_index[info.name],
                                           physicsClientId=self.client)[0] for info in JOINTS}

    def pose_tuple(self, body_id: int) -> tuple[float, ...]:
        pos, orn = p.getBasePositionAndOrientation(body_id, physicsClientId=self.client)
        return pos + orn

    def pose(self, body_id: int) -> np.ndarray:
        return np.array(self.pose_tuple(body_id))

    def poses(self) -> list[tuple[float, ...]]:
        """Base and object poses (x y z qx qy qz qw): demonstrator, imitator, their objects."""
        return [self.pose_tuple(b) for b in self._pose_bodies]

    def contact(self, role: int, link_name: str) -> bool:
        """Whether the named link of a robot touches that robot's object."""
        rid = self.robots[role]
        link = self.joint_index[_JOINT_OF_LINK[link_name]]
        return bool(p.getContactPoints(rid, self.objects[role], linkIndexA=link,
                                       physicsClientId=self.client))

    def close(self) -> None:
        if hasattr(self, "step_io"):
            self.step_io.close()
        if self._model is not None:
            self._model.close()
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_ASLEEP = p.ACTIVATION_STATE_ENABLE_SLEEPING | p.ACTIVATION_STATE_SLEEP
_AWAKE = p.ACTIVATION_STATE_DISABLE_SLEEPING | p.ACTIVATION_STATE_WAKE_UP

# A link's index in pybullet is the index of the joint that has it as child.
_JOINT_OF_LINK = {
    "forearm_left": "upper_arm_forearm_left",
    "forearm_right": "upper_arm_forearm_right",
    "upper_arm_left": "shoulder_upper_arm_left",
    "upper_arm_right": "shoulder_upper_arm_right",
}
