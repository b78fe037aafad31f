"""A robot's control-step I/O through pybullet's own C API, from compiled code.

pybullet's Python functions are thin wrappers over its C API (examples/pybullet/pybullet.c in
bullet3): each parses its arguments, submits one command to the physics server, and builds
Python tuples of the answer.  A control step needs three of them (the motors, the step, the
joints; two more for the poses a logged step records), and their wrapping cost about 20 µs
of a step whose physics is about 85 (bench/bench_sim.py).  The C functions behind them are
exported by the library pybullet loaded, and a connection's client handle sits in pybullet's
table ``sPhysicsClients1``, whose address the library's symbol table gives.  With it the
compiled loop submits the same commands with the same values in the same order as the
wrappers do, so the physics and the step data are the same to the bit
(tests/test_direct_io.py holds it against the Python path).

The joints' and the base's state come from one state request, where the wrappers make two;
both read the same state, since nothing steps in between.  The joints' positions are read from
the answer's state vector q at their q indices, the doubles ``b3GetJointState`` copies out,
without its lookup of each joint's info on every call.

Where the table cannot be found or does not answer as pybullet does (a stripped build,
another pybullet), ``robot_io`` returns None and the loop goes through pybullet's Python
functions, which give the same data, only slower.
"""

from __future__ import annotations

import ctypes
import functools
import mmap
import struct
import weakref
from dataclasses import dataclass

import numba
import numpy as np

from . import kernels, physics_clock
from .ccall import call_i32, call_i64, load_f64

jit = numba.njit(cache=True, nogil=True)

# The C functions, by their index in the address table a loop is given.
_FUNCTIONS = ("b3JointControlCommandInit2", "b3JointControlSetDesiredPosition",
              "b3JointControlSetKp", "b3JointControlSetDesiredVelocity", "b3JointControlSetKd",
              "b3JointControlSetMaximumForce", "b3JointControlSetDesiredForceTorque",
              "b3SubmitClientCommandAndWaitStatus", "b3InitStepSimulationCommand",
              "b3GetStatusType", "b3RequestActualStateCommandInit", "b3GetStatusActualState")
(CONTROL_INIT, SET_POSITION, SET_KP, SET_VELOCITY, SET_KD, SET_MAX_FORCE, SET_TORQUE, SUBMIT,
 STEP_INIT, STATUS_TYPE, STATE_INIT, ACTUAL_STATE) = range(len(_FUNCTIONS))
# SharedMemoryPublic.h (bullet3 3.2.x): EnumSharedMemoryServerStatus and the control modes
# (pybullet.POSITION_CONTROL and TORQUE_CONTROL; tests/test_direct_io.py checks them).  Not read
# from pybullet here: importing it prints its banner, and the kernels that import this module
# are loaded by commands that must not print it before their own errors.
ACTUAL_STATE_DONE, STEP_DONE = 21, 26
POSITION_VELOCITY_PD, TORQUE = 2, 1
# What a step's I/O returns: done, or which of its calls failed, in the words pybullet's
# wrappers raise (a failed step, which they pass over in silence, is raised too).
DONE, STEP_FAILED, JOINTS_FAILED, POSE_FAILED = range(4)
FAILURES = {STEP_FAILED: "stepSimulation failed.", JOINTS_FAILED: "getJointState failed.",
            POSE_FAILED: "GetBasePositionAndOrientation failed."}
_TABLE = "sPhysicsClients1"


def failure(code: int) -> Exception:
    """What pybullet's own wrapper raises for the call that failed."""
    import pybullet

    return pybullet.error(FAILURES[code])


@dataclass
class RobotIO:
    """Everything the compiled step needs to drive one robot: the C functions' addresses,
    the connection's handle, the robot's and its object's ids, its driven joints with their
    position (q) and velocity (u) indices, and the constant motor arguments pybullet's
    ``setJointMotorControlArray`` is given for them."""

    functions: np.ndarray  # int64 addresses, in _FUNCTIONS order
    handle: int
    robot: int
    object: int
    joints: np.ndarray  # int32
    q_index: np.ndarray  # int32
    u_index: np.ndarray  # int32
    velocity_gains: np.ndarray
    forces: np.ndarray
    torque: bool
    pointer: np.ndarray  # scratch: one const double*
    clock: np.ndarray  # the world's physics clock (sim/physics_clock.py)

    def args(self) -> tuple:
        return (self.functions, self.handle, self.robot, self.object, self.joints,
                self.q_index, self.u_index, self.velocity_gains, self.forces, self.torque,
                self.pointer, self.clock)


@jit
def _read_state(fn, handle, body, pointer, q_index, current, pose) -> bool:
    """One state request for ``body``: the positions at ``q_index`` of its state vector q (its
    joints') into ``current`` and its base pose (x y z qx qy qz qw, q's first 7) into ``pose``
    (given one).  q is read where the answer holds it: ``b3GetJointState`` reads the same
    doubles from there, but first looks the joint up with ``b3GetJointInfo``, which copies a
    2 KB record per joint per step (1.6 % of a training run's samples in ``perf``)."""
    status = call_i64(fn[SUBMIT], (handle, call_i64(fn[STATE_INIT], (handle, np.int32(body)))))
    if call_i32(fn[STATUS_TYPE], (status,)) != ACTUAL_STATE_DONE:
        return False
    zero = np.int64(0)
    pointer[0] = 0
    call_i32(fn[ACTUAL_STATE], (status, zero, zero, zero, zero, pointer.ctypes.data, zero, zero))
    if pointer[0] == 0:  # an answer without a state: CURRENT keeps the last whole readout
        return False
    for j in range(q_index.size):
        current[j] = load_f64(pointer[0], q_index[j])
    for k in range(pose.size):
        pose[k] = load_f64(pointer[0], k)
    return True


@jit
def _now(clock) -> int:
    """CLOCK_MONOTONIC in ns, through the clock's C function (sim/physics_clock.py)."""
    spec = clock[physics_clock.SECONDS:physics_clock.NANOSECONDS + 1]
    call_i32(clock[physics_clock.ADDRESS], (np.int32(physics_clock.MONOTONIC),
                                            spec.ctypes.data))
    return spec[0] * 1_000_000_000 + spec[1]


@jit
def _timed_submit(fn, handle, command, clock) -> int:
    """Submit a step command: its time into the clock's total, and one more step."""
    clock[physics_clock.STEPS] += 1
    if clock[physics_clock.ADDRESS] == 0:
        return call_i64(fn[SUBMIT], (handle, command))
    start = _now(clock)
    status = call_i64(fn[SUBMIT], (handle, command))
    clock[physics_clock.TOTAL_NS] += _now(clock) - start
    return status


@jit
def step(fn, handle, robot, obj, joints, q_index, u_index, velocity_gains, forces, torque,
         pointer, clock, state, base, object_pose) -> int:
    """``World.stepper``'s step in C calls: the motor state's commands to the robot's
    motors, one physics step (timed into ``clock``), its joints back into CURRENT and, given
    rows (``base``, ``object_pose``, 7 each; empty: not logged), its base and object poses.
    DONE, or the failure of the call that failed."""
    cmd = call_i64(fn[CONTROL_INIT], (handle, np.int32(robot),
                                      np.int32(TORQUE if torque else POSITION_VELOCITY_PD)))
    for j in range(joints.size):
        u = u_index[j]
        if torque:
            call_i32(fn[SET_TORQUE], (cmd, u, state[kernels.TORQUE, j]))
        else:
            call_i32(fn[SET_POSITION], (cmd, q_index[j], state[kernels.REFERENCE, j]))
            call_i32(fn[SET_KP], (cmd, u, state[kernels.GAINS, j]))
            call_i32(fn[SET_VELOCITY], (cmd, u, state[kernels.VELOCITY, j]))
            call_i32(fn[SET_KD], (cmd, u, velocity_gains[j]))
            call_i32(fn[SET_MAX_FORCE], (cmd, u, forces[j]))
    call_i64(fn[SUBMIT], (handle, cmd))
    status = _timed_submit(fn, handle, call_i64(fn[STEP_INIT], (handle,)), clock)
    if call_i32(fn[STATUS_TYPE], (status,)) != STEP_DONE:
        return STEP_FAILED
    if not _read_state(fn, handle, robot, pointer, q_index, state[kernels.CURRENT], base):
        return JOINTS_FAILED
    if object_pose.size and not _read_state(fn, handle, obj, pointer, q_index[:0],
                                            state[kernels.CURRENT], object_pose):
        return POSE_FAILED
    return DONE


# ---------------------------------------------------------------- finding the C API
@functools.cache
def _library() -> tuple[ctypes.CDLL, int] | None:
    """pybullet's library and the address of its client table, or None."""
    import pybullet as p

    try:
        lib = ctypes.CDLL(p.__file__)  # the library already loaded: dlopen hands it back
        offsets = _symbols(p.__file__, (_TABLE, "b3CanSubmitCommand"))
        start = ctypes.cast(lib.b3CanSubmitCommand, ctypes.c_void_p).value \
            - offsets["b3CanSubmitCommand"]
        return lib, start + offsets[_TABLE]
    except (OSError, AttributeError, KeyError, ValueError, struct.error):
        return None


def _symbols(path: str, names: tuple[str, ...]) -> dict[str, int]:
    """The values of the named symbols in an ELF64 library's symbol table (.symtab, which
    holds local symbols too); KeyError if one is not there."""
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
        if data[:6] != b"\x7fELF\x02\x01":
            raise ValueError("not a little-endian ELF64 library")
        shoff, = struct.unpack_from("<Q", data, 0x28)
        shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
        sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                    for i in range(shnum)]
        for _, kind, _, _, offset, size, link, *_ in sections:
            if kind != 2:  # SHT_SYMTAB
                continue
            strings, string_size = sections[link][4], sections[link][5]
            table = np.frombuffer(data, dtype=np.dtype([("name", "<u4"), ("info", "u1"),
                                                        ("other", "u1"), ("shndx", "<u2"),
                                                        ("value", "<u8"), ("size", "<u8")]),
                                  count=size // 24, offset=offset).copy()
            found = {}
            for name in names:
                at = data.find(b"\0" + name.encode() + b"\0", strings, strings + string_size)
                hits = table["value"][table["name"] == at + 1 - strings] if at >= 0 else []
                if len(hits):
                    found[name] = int(hits[0])
            return {name: found[name] for name in names}
    raise KeyError("no symbol table")


def _handle(client: int) -> tuple[ctypes.CDLL, int] | None:
    found = _library()
    if found is None or not 0 <= client < 1024:  # pybullet's MAX_PHYSICS_CLIENTS
        return None
    lib, table = found
    handle = ctypes.c_void_p.from_address(table + 8 * client).value
    lib.b3CanSubmitCommand.argtypes = [ctypes.c_void_p]
    if not handle or lib.b3CanSubmitCommand(handle) != 1:
        return None
    return lib, handle


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def robot_io(world, role: int) -> RobotIO | None:
    """Robot ``role``'s C-API step I/O in ``world``, checked against pybullet's own answers
    (the joints' positions and base pose read both ways must agree), or None."""
    cache = _CACHE.setdefault(world, {})
    if role not in cache:
        cache[role] = _robot_io(world, role)
    return cache[role]


def _robot_io(world, role: int) -> RobotIO | None:
    import pybullet as p

    found = _handle(world.client)
    if found is None:
        return None
    lib, handle = found
    c, rid = world.client, world.robots[role]
    infos = [p.getJointInfo(rid, j, physicsClientId=c) for j in world.driven]
    motor = world.motor
    io = RobotIO(
        np.array([ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
                  for name in _FUNCTIONS], dtype=np.int64),
        handle, rid, world.objects[role], np.array(world.driven, dtype=np.int32),
        np.array([i[3] for i in infos], dtype=np.int32),
        np.array([i[4] for i in infos], dtype=np.int32),
        np.array(world.velocity_gains, dtype=np.float64),
        np.array(getattr(motor, "forces", [0.0] * len(infos)), dtype=np.float64),
        world.torque, np.zeros(1, dtype=np.int64), world.clock)
    current, pose = np.empty(len(infos)), np.empty(7)
    if not _read_state(io.functions, handle, rid, io.pointer, io.q_index, current, pose):
        return None
    states = p.getJointStates(rid, world.driven, physicsClientId=c)
    position, orientation = p.getBasePositionAndOrientation(rid, physicsClientId=c)
    if current.tolist() != [s[0] for s in states] or \
            pose.tolist() != list(position + orientation):
        return None
    return io
