"""The step backend through pybullet's C API, from compiled code: the default where it checks.

A control step needs three of pybullet's Python functions (the motors, the step, the joints;
two more for the poses a logged step keeps), and their wrappers' parsing and tuple building
cost a good share of a step (bench/bench_sim.py measures it).  Here the whole action is one
compiled loop (``run``): per step ``base.between``, then the same commands with the same
values in the same order as the wrappers send (``send``, ``step``), so the physics and the
step data are the same to the bit (tests/test_step_io.py holds it against the Python backend).

The joints' and the base's state come from one state request, where the wrappers make two;
both read the same state, since nothing steps in between.  The joints' positions are read from
the answer's state vector q at their q indices, the doubles ``b3GetJointState`` copies out,
without its lookup of each joint's info on every call.

What the C calls rely on is capi_platform.py's; ``CapiStepIO.probe`` checks what it can
before the first use (the library, the C API's version, the client's handle, a state request
read both ways, one step taken both ways from the same reset and compared to the bit) and
raises ``Unusable`` where anything differs.  A closed world's handle is dead: ``close`` zeroes
it, and a step through it returns CLOSED without a call.  A live demonstrator is driven
through pybullet's Python functions (sim/stepio/pyapi.py).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import pybullet as p
from numba.extending import overload

from .. import kernels, physics_clock
from ..motor import ServoMotor, TorqueMotor
from . import base
from . import capi_platform as c
from .base import ActionRun, Demonstration, Live, Poses
from .capi_platform import Unusable
from .pyapi import PythonStepIO

jit = numba.njit(cache=True, nogil=True)

# What a step's I/O returns: done, or which of its calls failed, in the words pybullet's
# wrappers raise (a failed step, which they pass over in silence, is raised too), or that the
# world was closed; and what ``run`` returns for a refused command.
DONE, STEP_FAILED, JOINTS_FAILED, POSE_FAILED, CLOSED = range(5)
FAILURES = {STEP_FAILED: "stepSimulation failed.", JOINTS_FAILED: "getJointState failed.",
            POSE_FAILED: "GetBasePositionAndOrientation failed.",
            CLOSED: "the world was closed."}
REFUSED = -1
# the command of the probe's step: every joint driven, each output another value
PROBE_OUTPUT = np.linspace(-0.9, 0.9, 8)


class CapiRobot(NamedTuple):
    """Everything the compiled step needs to drive one robot: the C functions' addresses
    (capi_platform.FUNCTIONS order), the connection's handle (0 once its world is closed), the
    robot's and its object's ids, its driven joints with their position (q) and velocity (u)
    indices, scratch for one ``const double*``, the world's physics clock, and the status
    codes of a state request and a step done (capi_platform's, as the probe found them)."""

    functions: np.ndarray  # int64
    handle: np.ndarray  # int64[1]
    robot: int
    object: int
    joints: np.ndarray  # int32
    q_index: np.ndarray  # int32
    u_index: np.ndarray  # int32
    pointer: np.ndarray  # int64[1]
    clock: np.ndarray  # sim/physics_clock.py
    state_done: int
    step_done: int


def failure(code: int) -> Exception:
    """What pybullet's own wrapper raises for the call that failed."""
    return p.error(FAILURES[code])


# ---------------------------------------------------------------- the compiled step
def _send_servo(motor, api, state, handle) -> None:
    fn = api.functions
    command = c.control_init(fn[c.CONTROL_INIT], (handle, api.robot, c.POSITION_VELOCITY_PD))
    for j in range(api.joints.size):
        u = api.u_index[j]
        c.set_position(fn[c.SET_POSITION], (command, api.q_index[j], state[kernels.REFERENCE, j]))
        c.set_kp(fn[c.SET_KP], (command, u, state[kernels.GAINS, j]))
        c.set_velocity(fn[c.SET_VELOCITY], (command, u, state[kernels.VELOCITY, j]))
        c.set_kd(fn[c.SET_KD], (command, u, motor.velocity_gains[j]))
        c.set_max_force(fn[c.SET_MAX_FORCE], (command, u, motor.forces[j]))
    c.submit(fn[c.SUBMIT], (handle, command))


def _send_torque(motor, api, state, handle) -> None:
    fn = api.functions
    command = c.control_init(fn[c.CONTROL_INIT], (handle, api.robot, c.TORQUE))
    for j in range(api.joints.size):
        c.set_torque(fn[c.SET_TORQUE], (command, api.u_index[j], state[kernels.TORQUE, j]))
    c.submit(fn[c.SUBMIT], (handle, command))


# per motor, the commands pybullet's setJointMotorControlArray sends for it (sim/motor.py's
# ``send``)
_SENDS = {ServoMotor: _send_servo, TorqueMotor: _send_torque}


def send(motor, api, state, handle) -> None:
    """The motor state's commands to the robot's motors, by the motor's kind."""
    _SENDS[type(motor)](motor, api, state, handle)


if not numba.config.DISABLE_JIT:
    @overload(send, jit_options={"cache": True})
    def _send(motor, api, state, handle):
        return _SENDS.get(getattr(motor, "instance_class", None))


@jit
def _read_state(api, handle, body, q_index, current, pose) -> bool:
    """One state request for ``body``: the positions at ``q_index`` of its state vector q (its
    joints') into ``current`` and its base pose (x y z qx qy qz qw, q's first 7) into ``pose``
    (given one).  q is read where the answer holds it: ``b3GetJointState`` reads the same
    doubles from there, but first looks the joint up with ``b3GetJointInfo``, which copies a
    2 KB record per joint per step."""
    fn, pointer = api.functions, api.pointer
    status = c.submit(fn[c.SUBMIT], (handle, c.state_init(fn[c.STATE_INIT], (handle, body))))
    if c.status_type(fn[c.STATUS_TYPE], (status,)) != api.state_done:
        return False
    pointer[0] = 0
    c.actual_state(fn[c.ACTUAL_STATE], (status, 0, 0, 0, 0, pointer.ctypes.data, 0, 0))
    if pointer[0] == 0:  # an answer without a state: CURRENT keeps the last whole readout
        return False
    for j in range(q_index.size):
        current[j] = c.load_f64(pointer[0], q_index[j])
    for k in range(pose.size):
        pose[k] = c.load_f64(pointer[0], k)
    return True


@jit
def _now(clock) -> int:
    """CLOCK_MONOTONIC in ns, through the clock's C function (sim/physics_clock.py)."""
    spec = clock[physics_clock.SECONDS:physics_clock.NANOSECONDS + 1]
    c.clock_gettime(clock[physics_clock.ADDRESS], (physics_clock.MONOTONIC, spec.ctypes.data))
    return spec[0] * 1_000_000_000 + spec[1]


@jit
def _timed_submit(api, handle, command) -> int:
    """Submit a step command: its time into the clock's total, and one more step."""
    clock = api.clock
    clock[physics_clock.STEPS] += 1
    if clock[physics_clock.ADDRESS] == 0:
        return c.submit(api.functions[c.SUBMIT], (handle, command))
    start = _now(clock)
    status = c.submit(api.functions[c.SUBMIT], (handle, command))
    clock[physics_clock.TOTAL_NS] += _now(clock) - start
    return status


@jit
def step(api, motor, state, base_pose, object_pose) -> int:
    """One control step's I/O in C calls: the motor state's commands to the robot's motors,
    one physics step (timed into the clock), its joints back into CURRENT and, given rows
    (``base_pose``, ``object_pose``, 7 each; empty: not kept), its base and object poses.
    DONE, or the failure of the call that failed (CLOSED: none was made)."""
    handle = api.handle[0]
    if handle == 0:
        return CLOSED
    send(motor, api, state, handle)
    status = _timed_submit(api, handle, c.step_init(api.functions[c.STEP_INIT], (handle,)))
    if c.status_type(api.functions[c.STATUS_TYPE], (status,)) != api.step_done:
        return STEP_FAILED
    if not _read_state(api, handle, api.robot, api.q_index, state[kernels.CURRENT], base_pose):
        return JOINTS_FAILED
    if object_pose.size and not _read_state(api, handle, api.object, api.q_index[:0],
                                            state[kernels.CURRENT], object_pose):
        return POSE_FAILED
    return DONE


@jit
def run(n, controller, readout, motor, state, api, xs, base_rows, object_rows):
    """A whole action of ``n`` steps (base.py's module text): per step ``base.between``, then
    ``step``; the demonstrator's angles ``xs[t]`` (its replay); ``base_rows`` and
    ``object_rows``: (n, 7) for the imitator's poses, or (n, 0) when they are not kept.
    Returns the steps whose I/O completed, and DONE or why it stopped (REFUSED, a failure)."""
    y = np.empty(readout.start.size)
    for t in range(n):
        if not base.between(t, controller, readout, motor, state, xs[t], y):
            return t, REFUSED
        code = step(api, motor, state, base_rows[t], object_rows[t])
        if code != DONE:
            return t, code
    base.finish(n, controller, readout, state, xs[n], y)
    return n, DONE


# ---------------------------------------------------------------- the backend
class CapiStepIO(base.StepIO):
    name = "c_api"

    def __init__(self, world, api: CapiRobot):
        super().__init__(world)
        self.api = api
        self._python = PythonStepIO(world)  # for a live demonstrator

    def _steps(self, controller, demonstration: Demonstration,
               poses: Poses | None) -> ActionRun:
        if isinstance(demonstration, Live):
            return self._python._steps(controller, demonstration, poses)
        w = self.world
        n = demonstration.steps
        rows = ((poses.imitator_base, poses.imitator_object) if poses is not None
                else (np.empty((n, 0)),) * 2)
        done, code = run(n, controller, w.readouts[1], w.motor, w.motor_state[1], self.api,
                         demonstration.angles, *rows)
        if code == REFUSED:
            return ActionRun(done, refused=True)
        return ActionRun(done, error=failure(code) if code != DONE else None)

    def close(self) -> None:
        super().close()
        self._python.close()
        self.api.handle[0] = 0

    @classmethod
    def probe(cls, world) -> CapiStepIO:
        """The backend for robot 1 of ``world``, checked as the module's text says;
        Unusable, naming what differs, where it does not check."""
        library = c.library()
        role, client = 1, world.client
        rid, joints = world.robots[role], world.driven
        infos = [p.getJointInfo(rid, j, physicsClientId=client) for j in joints]
        api = CapiRobot(library.functions, np.array([library.handle(client)], np.int64), rid,
                        world.objects[role], np.array(joints, dtype=np.int32),
                        np.array([i[3] for i in infos], dtype=np.int32),
                        np.array([i[4] for i in infos], dtype=np.int32),
                        np.zeros(1, dtype=np.int64), world.clock, c.ACTUAL_STATE_DONE,
                        c.STEP_DONE)
        current, pose = np.empty(len(joints)), np.empty(7)
        if not _read_state(api, api.handle[0], rid, api.q_index, current, pose):
            raise Unusable(f"a state request through the C API did not answer with status "
                           f"{c.ACTUAL_STATE_DONE}")
        if (current.tolist(), pose.tolist()) != _python_state(world, role):
            raise Unusable("a state read through the C API differs from pybullet's own")
        # one step each way from the same reset (two steps the world's clock counts)
        stepped = []
        for through_c in (True, False):
            world.reset()
            state = world.motor_state[role]
            world.motor.command(PROBE_OUTPUT, state)
            if through_c:
                code = step(api, world.motor, state, np.empty(0), np.empty(0))
                if code != DONE:
                    raise Unusable(f"a step through the C API failed ({FAILURES[code]!r} "
                                   f"with the status codes {c.STEP_DONE}, "
                                   f"{c.ACTUAL_STATE_DONE})")
            else:
                world.send(role)
                world.step()
            stepped.append(_python_state(world, role))
        world.reset()
        if stepped[0] != stepped[1]:
            raise Unusable("a step through the C API does not give the state pybullet's own "
                           "functions give (its commands' signatures differ?)")
        return cls(world, api)


def _python_state(world, role: int) -> tuple[list[float], list[float]]:
    """Robot ``role``'s driven joints' positions and base pose, read by pybullet's Python."""
    rid, client = world.robots[role], world.client
    states = p.getJointStates(rid, world.driven, physicsClientId=client)
    position, orientation = p.getBasePositionAndOrientation(rid, physicsClientId=client)
    return [s[0] for s in states], list(position + orientation)
