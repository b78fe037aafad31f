"""Calls to a C function by its address, and reads of memory by address, from compiled code.

numba can call a ctypes function, but then bakes its address into the machine code and cannot
cache the compiled loop; these intrinsics take the address as an ordinary int64 argument, so
the loop that uses them (sim/direct.py) is compiled once and cached like every other kernel.
On x86-64 and arm64 a pointer or a C ``int`` travels in the same register as an int64 or
int32 does, so a handle is passed as an int64 and an ``int`` as an int32.
"""

from __future__ import annotations

import ctypes

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _caller(result):
    @intrinsic
    def call(typingctx, address, args):
        if not isinstance(address, types.Integer) or not isinstance(args, types.BaseTuple):
            return None

        def codegen(context, builder, signature, llargs):
            target, packed = llargs
            values = cgutils.unpack_tuple(builder, packed, len(args))
            fnty = ir.FunctionType(context.get_value_type(result),
                                   [context.get_value_type(t) for t in args])
            return builder.call(builder.inttoptr(target, fnty.as_pointer()), values)

        return result(address, args), codegen

    return call


#: ``call_i64(address, (arguments...))``: a C function returning a pointer or a 64-bit integer
call_i64 = _caller(types.int64)
#: the same for a function returning a C ``int``
call_i32 = _caller(types.int32)


@intrinsic
def load_f64(typingctx, address, index):
    """The double at ``address`` + 8 * ``index`` (a C ``const double*`` the library owns)."""
    if not isinstance(address, types.Integer) or not isinstance(index, types.Integer):
        return None

    def codegen(context, builder, signature, llargs):
        target, k = llargs
        pointer = builder.inttoptr(target, ir.DoubleType().as_pointer())
        return builder.load(builder.gep(pointer, [k]))

    return types.float64(address, index), codegen


# ---------------------------------------------------------------- the same, uncompiled
# With numba off (NUMBA_DISABLE_JIT: the mutation run, bench/mutation.py) the loop that uses
# these runs as plain Python, and so do they, through ctypes: slower, the same calls.
_C_TYPES = {np.int32: ctypes.c_int32, np.int64: ctypes.c_int64, int: ctypes.c_int64,
            np.float64: ctypes.c_double, float: ctypes.c_double}


def _python_caller(result):
    def call(address, args):
        kinds = [_C_TYPES[type(a)] for a in args]
        function = ctypes.CFUNCTYPE(result, *kinds)(int(address))
        return function(*(kind(a) for kind, a in zip(kinds, args, strict=True)))

    return call


if numba.config.DISABLE_JIT:
    call_i64 = _python_caller(ctypes.c_int64)  # noqa: F811
    call_i32 = _python_caller(ctypes.c_int32)  # noqa: F811

    def load_f64(address, index):  # noqa: F811
        return ctypes.c_double.from_address(int(address) + 8 * int(index)).value
