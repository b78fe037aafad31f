"""The walk over a decompressed chunk's records and the copy of its rows' fields, compiled.

Reading a log is, chunk by chunk, a walk over its records (a /step Message record every 363
bytes, a /trial one every ~100 steps) and a copy of the fields a reader wants out of them.  In
Python, even vectorised over runs of steps, those two cost more than decompressing the chunk,
and they hold the GIL, so the read-ahead threads that decompress (zstd releases it) could not
run beside them.  Here both are numba kernels that release the GIL:

- ``index`` finds a chunk's /step rows (where each payload starts, its log time, whether it has
  the CDR header) and its other messages, in the read-ahead thread right after decompressing;
- ``Copier`` copies the named fields of rows straight into the caller's arrays (a column each,
  or the packed rows of ``read_log``), one field at a time with unaligned 8/4/2-byte moves: no
  per-field list of slices and no concatenation.

Only the common case is compiled: a chunk holding Message records alone, the /step ones all of
the schema's length.  Anything else (a Schema or Channel record, a record cut short, a /step
message of another length) makes ``index`` return None: the reader's plain-Python walk
(``reader._Walk.walk_records``), the reference these kernels are tested against
(tests/test_log_walk.py), then reads that chunk and says what is wrong with it, as before.  With
NUMBA_DISABLE_JIT (the mutation run, bench/mutation.py), or on a big-endian machine, the plain
paths are used throughout.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numba
import numpy as np
from llvmlite import ir
from mcap.opcode import Opcode
from numba import types
from numba.extending import intrinsic

from grounding.logging import cdr
from grounding.logging.mcap_layout import MESSAGE_HEADER, RECORD_PREFIX

# the kernels read the records' integers in the machine's byte order: a little-endian one's
COMPILED = not numba.config.DISABLE_JIT and sys.byteorder == "little"
jit = numba.njit(cache=True, nogil=True)

_MESSAGE, _SCHEMA, _CHANNEL = int(Opcode.MESSAGE), int(Opcode.SCHEMA), int(Opcode.CHANNEL)
_LOG_TIME = RECORD_PREFIX + 2 + 4  # a Message record's log time: after channel id and sequence
_CDR_HEADER = int.from_bytes(cdr.ENCAPSULATION, "little")
_SHORTEST = MESSAGE_HEADER - RECORD_PREFIX  # a Message record's body without a payload


@dataclass
class Block:
    """Rows of one message layout inside a buffer: row i's payload starts at ``buf[pos[i]]``,
    its log time is ``log_time[i]``.  ``headers_ok``: every payload starts with the CDR
    little-endian header (checked where the rows were found; reported by their reader)."""

    layout: cdr.CdrLayout
    buf: np.ndarray  # uint8
    pos: np.ndarray  # int64
    log_time: np.ndarray  # uint64
    headers_ok: bool = True

    def __len__(self) -> int:
        return len(self.pos)

    def split(self, n: int) -> tuple[Block, Block]:
        return (Block(self.layout, self.buf, self.pos[:n], self.log_time[:n], self.headers_ok),
                Block(self.layout, self.buf, self.pos[n:], self.log_time[n:], self.headers_ok))

    def field(self, name: str) -> np.ndarray:
        """One field of every row, as a new array of its wire type."""
        return gather([self], [name])[name]


def gather(blocks: list[Block], fields: list[str]) -> dict[str, np.ndarray]:
    """The named fields of ``blocks`` (one layout) as new contiguous arrays: one copy each."""
    out = Columns(blocks[0].layout, fields, sum(len(b) for b in blocks))
    for block in blocks:
        out.add(block)
    return out.arrays


class Columns:
    """Arrays of ``n`` rows, of their wire types, for the named fields of ``layout`` (and
    ``log_time``: the rows' log times), filled block after block by ``add``."""

    def __init__(self, layout: cdr.CdrLayout, fields: list[str], n: int):
        wire = layout.wire
        self.arrays = {name: np.empty(n, np.uint64) if name == "log_time" else
                       np.empty((n, *wire.fields[name][0].shape), wire.fields[name][0].base)
                       for name in fields}
        copied = [name for name in fields if name != "log_time"]
        self._copier = Copier([wire.fields[name][1] for name in copied],
                              [byte_rows(self.arrays[name]) for name in copied])
        self._times = self.arrays.get("log_time")
        self.rows = 0

    def add(self, block: Block) -> None:
        self._copier.copy(block.buf, block.pos, self.rows)
        if self._times is not None:
            self._times[self.rows:self.rows + len(block)] = block.log_time
        self.rows += len(block)

    def filled(self) -> dict[str, np.ndarray]:
        """The rows added so far (views of the arrays)."""
        return {name: a[:self.rows] for name, a in self.arrays.items()}


def byte_rows(array: np.ndarray) -> np.ndarray:
    """A C-contiguous array as (rows, bytes of a row) uint8: a destination of ``Copier``."""
    if not array.flags.c_contiguous:
        raise ValueError("byte_rows needs a C-contiguous array (a copy would be written)")
    row = array.dtype.itemsize * int(np.prod(array.shape[1:]))
    return array.view(np.uint8).reshape(len(array), row)


class Copier:
    """Copies ``nbytes`` at ``offsets[f]`` of each row's payload into row ``row0 + i`` of
    ``outs[f]``, a (rows, nbytes) uint8 array whose rows may be strided (a field of packed
    rows) but whose bytes within a row are contiguous."""

    def __init__(self, offsets: list[int], outs: list[np.ndarray]):
        for out in outs:
            if (out.dtype != np.uint8 or out.ndim != 2 or out.strides[1] != 1
                    or not out.flags.writeable):
                raise ValueError("a Copier destination is (rows, nbytes) uint8, bytes contiguous")
        self.offsets = [int(o) for o in offsets]
        self.outs = outs
        # the bytes of a row's payload that are read: the kernel checks them against the buffer
        self._span = (min(self.offsets, default=0),
                      max((o + out.shape[1] for o, out in zip(self.offsets, outs, strict=True)),
                          default=0))
        # the kernel's plan: payload offset, bytes, address of row 0, bytes between rows
        self._table = np.array([(o, out.shape[1], out.ctypes.data, out.strides[0])
                                for o, out in zip(self.offsets, outs, strict=True)],
                               dtype=np.int64).reshape(-1, 4)

    def copy(self, buf: np.ndarray, pos: np.ndarray, row0: int) -> None:
        n = len(pos)
        if buf.dtype != np.uint8 or buf.ndim != 1:
            raise ValueError("a Copier reads a 1-d uint8 buffer")
        for out in self.outs:  # the kernel writes by address: the rows it may write
            if not 0 <= row0 <= row0 + n <= len(out):
                raise IndexError(f"rows {row0}..{row0 + n} of a {len(out)}-row destination")
        if n and COMPILED:
            if not _copy(buf, pos, self._table, row0, self._span[0], self._span[1]):
                raise IndexError(f"rows past the end of a {len(buf)}-byte buffer")
        elif n:
            for offset, out in zip(self.offsets, self.outs, strict=True):
                out[row0:row0 + n] = copy_reference(buf, pos, offset, out.shape[1])


def copy_reference(buf: np.ndarray, pos: np.ndarray, offset: int, nbytes: int) -> np.ndarray:
    """``nbytes`` at ``offset`` of each row's payload, as (rows, nbytes) uint8: the plain
    numpy path (``Copier`` without numba, and the kernel's specification)."""
    return buf[pos[:, None] + (offset + np.arange(nbytes))]


def index(data: np.ndarray, channel: int, length: int) -> Indexed | None:
    """A chunk's /step rows (Message records on ``channel``, their body ``length`` bytes) and
    its other messages; None where the chunk holds anything the plain walk must judge (or
    without numba)."""
    if data.dtype != np.uint8 or data.ndim != 1:
        raise ValueError("index walks a 1-d uint8 buffer")
    if not COMPILED:
        return None
    ok, pos, times, others, headers_ok = _index(data, channel, length)
    return Indexed(channel, pos, times, others, bool(headers_ok)) if ok else None


@dataclass(frozen=True)
class Indexed:
    """What ``index`` found: for ``channel``, the payload starts and log times of its rows,
    whether each has the CDR header, and (body start, end) of every other Message record."""

    channel: int
    pos: np.ndarray
    log_time: np.ndarray
    others: np.ndarray
    headers_ok: bool


# -- the kernels ----------------------------------------------------------------------------

def _moves(bits: int):
    """Unaligned loads of ``bits`` from a uint8 array, and stores to an address."""
    kind = ir.IntType(bits)
    value = getattr(types, f"uint{bits}")

    @intrinsic
    def load(typingctx, array, at):
        if not isinstance(array, types.Array) or not isinstance(at, types.Integer):
            return None

        def codegen(context, builder, signature, args):
            data = context.make_array(signature.args[0])(context, builder, args[0]).data
            pointer = builder.bitcast(builder.gep(data, [args[1]]), kind.as_pointer())
            return builder.load(pointer, align=1)

        return value(array, types.intp), codegen

    @intrinsic
    def store(typingctx, address, number):
        if not isinstance(address, types.Integer) or not isinstance(number, types.Integer):
            return None

        def codegen(context, builder, signature, args):
            pointer = builder.inttoptr(args[0], kind.as_pointer())
            builder.store(context.cast(builder, args[1], signature.args[1], value), pointer,
                          align=1)
            return context.get_dummy_value()

        return types.void(types.intp, number), codegen

    return load, store


_load8, _store8 = _moves(8)
_load16, _store16 = _moves(16)
_load32, _store32 = _moves(32)
_load64, _store64 = _moves(64)


@jit
def _move(address, data, at, n):
    """``n`` bytes from ``data[at:]`` to ``address``; ``n`` a constant where it is called, so
    each call compiles to a few moves."""
    while n >= 8:
        _store64(address, _load64(data, at))
        address, at, n = address + 8, at + 8, n - 8
    if n >= 4:
        _store32(address, _load32(data, at))
        address, at, n = address + 4, at + 4, n - 4
    if n >= 2:
        _store16(address, _load16(data, at))
        address, at, n = address + 2, at + 2, n - 2
    if n:
        _store8(address, _load8(data, at))


@jit
def _rows(data, pos, offset, n, address, stride):
    for i in range(pos.size):
        _move(address, data, pos[i] + offset, n)
        address += stride


@jit
def _copy(data, pos, table, row0, first, end):
    """Every field of ``table`` for the rows at ``pos`` (see ``Copier``); the sizes of the
    schema's fields get loops of their own, with the size a constant.  False, and nothing
    copied, if a row's bytes ``first``..``end`` of its payload are not all in ``data``."""
    for i in range(pos.size):
        if pos[i] + first < 0 or pos[i] + end > data.size:
            return False
    for f in range(table.shape[0]):
        offset, n, address, stride = table[f, 0], table[f, 1], table[f, 2], table[f, 3]
        address += row0 * stride
        if n == 32:
            _rows(data, pos, offset, 32, address, stride)
        elif n == 28:
            _rows(data, pos, offset, 28, address, stride)
        elif n == 4:
            _rows(data, pos, offset, 4, address, stride)
        elif n == 2:
            _rows(data, pos, offset, 2, address, stride)
        elif n == 1:
            _rows(data, pos, offset, 1, address, stride)
        else:
            _rows(data, pos, offset, n, address, stride)
    return True


@jit
def _index(data, channel, length):
    n = data.size
    most = n // (RECORD_PREFIX + length) + 1
    pos = np.empty(most, np.int64)
    times = np.empty(most, np.uint64)
    others = np.empty((n // (RECORD_PREFIX + _SHORTEST) + 1, 2), np.int64)
    rows, other, headers_ok = 0, 0, True
    p = 0
    while p < n:
        if n - p < RECORD_PREFIX:
            return False, pos[:0], times[:0], others[:0], False
        body = _load64(data, p + 1)
        if body > np.uint64(n - p - RECORD_PREFIX):
            return False, pos[:0], times[:0], others[:0], False
        end = p + RECORD_PREFIX + np.int64(body)
        op = data[p]
        if op == _MESSAGE:
            if body < _SHORTEST:
                return False, pos[:0], times[:0], others[:0], False
            if np.int64(_load16(data, p + RECORD_PREFIX)) == channel:
                if np.int64(body) != length:
                    return False, pos[:0], times[:0], others[:0], False
                pos[rows] = p + MESSAGE_HEADER
                times[rows] = _load64(data, p + _LOG_TIME)
                headers_ok &= _load32(data, p + MESSAGE_HEADER) == _CDR_HEADER
                rows += 1
            else:
                others[other, 0] = p + RECORD_PREFIX
                others[other, 1] = end
                other += 1
        elif op == _SCHEMA or op == _CHANNEL:  # they change what the walk knows: Python's
            return False, pos[:0], times[:0], others[:0], False
        p = end
    return True, pos[:rows], times[:rows], others[:other], headers_ok
