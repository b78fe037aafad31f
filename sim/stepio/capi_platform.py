"""What the C-API step backend assumes of the platform and of pybullet's build, in one place.

pybullet's Python functions are thin wrappers over its C API (examples/pybullet/pybullet.c in
bullet3).  The C functions are exported by the library pybullet loaded; a connection's client
handle sits in its table ``sPhysicsClients1``, which only the library's symbol table names.
The backend calls them from compiled code by their addresses.  That relies on:

- the library: an ELF64 little-endian shared object with a symbol table (.symtab) that names
  the client table, an object of ``MAX_PHYSICS_CLIENTS`` pointers, and every C function of
  ``FUNCTIONS`` as a function (``library``);
- the C API's version: pybullet's ``getAPIVersion()`` is ``API_VERSION``, the one whose
  headers (SharedMemoryPublic.h, PhysicsClientC_API.h of bullet3 3.2.x) give the functions'
  signatures below, the status codes and the control modes.  They are not in the library, so
  they are written here; a pybullet of another API version is not used;
- the calling convention (x86-64 System V, AArch64): a pointer or a handle travels in the
  register an int64 does, a C ``int`` as an int32 and a ``double`` as a float64, so a
  function is called through a pointer of its declared type (``c_function``);
- a live client: a handle from the table answers ``b3CanSubmitCommand`` with 1.

What cannot be read from the library is checked by what it does: the backend
(sim/stepio/capi.py) steps a world once through the C API and once through pybullet's Python
functions and takes the C API only where both give the same state to the bit, with the status
codes below.  Where anything here does not hold, ``Unusable`` says what, and the world steps
through pybullet's Python functions instead.

numba can call a ctypes function, but then bakes its address into the machine code and cannot
cache the compiled loop; these callers take the address as an ordinary int64 argument, so the
loop is compiled once and cached like every other kernel.  With numba off (NUMBA_DISABLE_JIT:
the mutation run) they call through ctypes with the same declared types.
"""

from __future__ import annotations

import ctypes
import functools
import mmap
import struct
from dataclasses import dataclass

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

API_VERSION = 202010061  # pybullet.getAPIVersion() of bullet3 3.2.x
MAX_PHYSICS_CLIENTS = 1024  # the client table's entries (PhysicsClientC_API's MAX_PHYSICS_CLIENTS)
POINTER_SIZE = 8
CLIENT_TABLE = "sPhysicsClients1"
# SharedMemoryPublic.h: EnumSharedMemoryServerStatus and the control modes (pybullet's
# POSITION_CONTROL and TORQUE_CONTROL; tests/test_step_io.py holds them to pybullet's)
ACTUAL_STATE_DONE = 21  # CMD_ACTUAL_STATE_UPDATE_COMPLETED
STEP_DONE = 26  # CMD_STEP_FORWARD_SIMULATION_COMPLETED
POSITION_VELOCITY_PD, TORQUE = 2, 1

# the C types of the declarations below, as the calling convention passes them
HANDLE = POINTER = types.int64
INT = types.int32
DOUBLE = types.float64
_C_TYPES = {types.int64: ctypes.c_int64, types.int32: ctypes.c_int32,
            types.float64: ctypes.c_double}
FUNCTIONS: list[str] = []  # the C functions the backend calls, in their address table's order


class Unusable(Exception):
    """The C API is not to be had as this file assumes it; the message says why."""


def c_call(result, *params):
    """A caller of a C function of the declared type ``result(params)`` by its address:
    ``f(address, (arguments...))`` in compiled code, each argument converted to its declared
    type first."""
    if numba.config.DISABLE_JIT:
        kinds = [_C_TYPES[t] for t in params]
        prototype = ctypes.CFUNCTYPE(_C_TYPES[result], *kinds)

        def python_call(address, args):
            return prototype(int(address))(*(k(a) for k, a in zip(kinds, args, strict=True)))

        return python_call

    @intrinsic
    def call(typingctx, address, args):
        if (not isinstance(address, types.Integer) or not isinstance(args, types.BaseTuple)
                or len(args) != len(params)):
            return None

        def codegen(context, builder, signature, llargs):
            target, packed = llargs
            values = [context.cast(builder, v, t, declared) for v, t, declared in
                      zip(cgutils.unpack_tuple(builder, packed, len(args)), args, params,
                          strict=True)]
            fnty = ir.FunctionType(context.get_value_type(result),
                                   [context.get_value_type(t) for t in params])
            return builder.call(builder.inttoptr(target, fnty.as_pointer()), values)

        return result(address, args), codegen

    return call


def c_function(name: str, result, *params):
    """``c_call`` for pybullet's C function ``name``, whose address is
    ``FUNCTIONS.index(name)`` of the table ``library`` gives."""
    FUNCTIONS.append(name)
    return c_call(result, *params)


# PhysicsClientC_API.h, bullet3 3.2.x
control_init = c_function("b3JointControlCommandInit2", HANDLE, HANDLE, INT, INT)
set_position = c_function("b3JointControlSetDesiredPosition", INT, HANDLE, INT, DOUBLE)
set_kp = c_function("b3JointControlSetKp", INT, HANDLE, INT, DOUBLE)
set_velocity = c_function("b3JointControlSetDesiredVelocity", INT, HANDLE, INT, DOUBLE)
set_kd = c_function("b3JointControlSetKd", INT, HANDLE, INT, DOUBLE)
set_max_force = c_function("b3JointControlSetMaximumForce", INT, HANDLE, INT, DOUBLE)
set_torque = c_function("b3JointControlSetDesiredForceTorque", INT, HANDLE, INT, DOUBLE)
submit = c_function("b3SubmitClientCommandAndWaitStatus", HANDLE, HANDLE, HANDLE)
step_init = c_function("b3InitStepSimulationCommand", HANDLE, HANDLE)
status_type = c_function("b3GetStatusType", INT, HANDLE)
state_init = c_function("b3RequestActualStateCommandInit", HANDLE, HANDLE, INT)
# (status, int* body, int* dof q, int* dof u, const double** inertial frame, const double** q,
# const double** q dot, const double** joint reaction forces)
actual_state = c_function("b3GetStatusActualState", INT, HANDLE, POINTER, POINTER, POINTER,
                          POINTER, POINTER, POINTER, POINTER)
# time.h: int clock_gettime(clockid_t, struct timespec *), found by sim/physics_clock.py
clock_gettime = c_call(INT, INT, POINTER)
(CONTROL_INIT, SET_POSITION, SET_KP, SET_VELOCITY, SET_KD, SET_MAX_FORCE, SET_TORQUE, SUBMIT,
 STEP_INIT, STATUS_TYPE, STATE_INIT, ACTUAL_STATE) = range(len(FUNCTIONS))


if numba.config.DISABLE_JIT:
    def load_f64(address, index):
        return ctypes.c_double.from_address(int(address) + 8 * int(index)).value
else:
    @intrinsic
    def load_f64(typingctx, address, index):
        """The double at ``address`` + 8 * ``index`` (a ``const double*`` the library owns)."""
        if not isinstance(address, types.Integer) or not isinstance(index, types.Integer):
            return None

        def codegen(context, builder, signature, llargs):
            target, k = llargs
            pointer = builder.inttoptr(target, ir.DoubleType().as_pointer())
            return builder.load(builder.gep(pointer, [k]))

        return types.float64(address, index), codegen


# ---------------------------------------------------------------- the library
@dataclass(frozen=True)
class Library:
    """pybullet's library as the backend uses it: loaded, its client table's address and its
    C functions' addresses (in ``FUNCTIONS`` order)."""

    cdll: ctypes.CDLL
    table: int
    functions: np.ndarray  # int64

    def handle(self, client: int) -> int:
        """The handle of pybullet client ``client``, a live one; Unusable if it is not."""
        if not 0 <= client < MAX_PHYSICS_CLIENTS:
            raise Unusable(f"client {client} is outside the client table")
        handle = ctypes.c_void_p.from_address(self.table + POINTER_SIZE * client).value
        can_submit = self.cdll.b3CanSubmitCommand
        can_submit.argtypes, can_submit.restype = [ctypes.c_void_p], ctypes.c_int
        if not handle or can_submit(handle) != 1:
            raise Unusable(f"client {client} has no live handle in {CLIENT_TABLE}")
        return handle


@functools.cache
def library() -> Library:
    """pybullet's library, checked as the module's text says; Unusable if it is not so."""
    import pybullet

    if pybullet.getAPIVersion() != API_VERSION:
        raise Unusable(f"pybullet's C API is version {pybullet.getAPIVersion()}, not the "
                       f"{API_VERSION} whose signatures and status codes this backend uses")
    if (pybullet.POSITION_CONTROL, pybullet.TORQUE_CONTROL) != (POSITION_VELOCITY_PD, TORQUE):
        raise Unusable("pybullet's control modes are not the ones this backend sends")
    try:
        cdll = ctypes.CDLL(pybullet.__file__)  # the library already loaded: dlopen hands it back
        names = (CLIENT_TABLE, *FUNCTIONS)
        symbols = symbols_of(pybullet.__file__, names)
        table_kind, table_size, table_at = symbols[CLIENT_TABLE]
        if table_kind != STT_OBJECT or table_size != MAX_PHYSICS_CLIENTS * POINTER_SIZE:
            raise Unusable(f"{CLIENT_TABLE} is not a table of {MAX_PHYSICS_CLIENTS} pointers")
        for name in FUNCTIONS:
            if symbols[name][0] != STT_FUNC:
                raise Unusable(f"{name} is not a function in pybullet's library")
        functions = np.array([ctypes.cast(getattr(cdll, name), ctypes.c_void_p).value
                              for name in FUNCTIONS], dtype=np.int64)
        # the table's address: where the library was loaded, from one function's address
        base = int(functions[0]) - symbols[FUNCTIONS[0]][2]
    except (OSError, AttributeError, KeyError, ValueError, struct.error) as e:
        raise Unusable(f"pybullet's library cannot be read as an ELF64 library with a symbol "
                       f"table ({type(e).__name__}: {e})") from None
    return Library(cdll, base + table_at, functions)


STT_OBJECT, STT_FUNC = 1, 2
_SYMBOL = np.dtype([("name", "<u4"), ("info", "u1"), ("other", "u1"), ("shndx", "<u2"),
                    ("value", "<u8"), ("size", "<u8")])


def symbols_of(path: str, names: tuple[str, ...]) -> dict[str, tuple[int, int, int]]:
    """The kind (STT_*), size and value of the named symbols in an ELF64 little-endian
    library's symbol table (.symtab, which holds local symbols too); KeyError if one is not
    there, ValueError if the file is not such a library."""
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
            table = np.frombuffer(data, dtype=_SYMBOL, count=size // _SYMBOL.itemsize,
                                  offset=offset).copy()
            found = {}
            for name in names:
                at = data.find(b"\0" + name.encode() + b"\0", strings, strings + string_size)
                hits = table[table["name"] == at + 1 - strings] if at >= 0 else table[:0]
                if len(hits):
                    found[name] = (int(hits[0]["info"]) & 0xF, int(hits[0]["size"]),
                                   int(hits[0]["value"]))
            return {name: found[name] for name in names}
    raise KeyError("no symbol table")
