"""Calls to a C function by its address, and reads of memory by address, from compiled code.

numba can call a ctypes function, but then bakes its address into the machine code and cannot
cache the compiled loop; these intrinsics take the address as an ordinary int64 argument, so
the loop that uses them (sim/direct.py) is compiled once and cached like every other kernel.
On x86-64 and arm64 a pointer or a C ``int`` travels in the same register as an int64 or
int32 does, so a handle is passed as an int64 and an ``int`` as an int32.
"""

from __future__ import annotations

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
