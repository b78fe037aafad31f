"""CDR (XCDR1, little endian) for the fixed-layout step and trial messages, done by numpy.

Every field of ``grounding_msgs/msg/Step`` and ``/Trial`` is a primitive or a fixed-size array of
one, so a message has one length and each field one byte offset.  A numpy structured dtype with
those explicit offsets therefore *is* the CDR layout: a whole block of rows packs into one
``(n, size)`` uint8 array with one assignment per field, and a concatenation of payloads decodes
with one ``np.frombuffer``: no per-message Python, which is what keeps logging and reading cheap
(bench/bench_logging.py).

Layout rules (OMG XCDR1 as ROS 2 uses it): a 4-byte encapsulation header ``00 01 00 00``
(CDR_LE), then each primitive aligned to its own size counted from the byte after the header;
fixed-size arrays carry no length prefix; padding bytes are zero, so identical rows give
identical bytes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from grounding.logging.errors import LogFormatError
from grounding.logging.schema import (
    N_HIDDEN,
    SCHEMA_NAME,
    TRIAL_DTYPE,
    TRIAL_FIELDS,
    TRIAL_SCHEMA_NAME,
    Field,
    step_dtype,
    step_fields,
)

ENCAPSULATION = bytes((0x00, 0x01, 0x00, 0x00))  # CDR little endian, no options
HEADER_SIZE = len(ENCAPSULATION)
HEADER_FIELD = "_cdr_encapsulation"  # the payload's CDR header, a field of `wire`


class CdrError(LogFormatError):
    """Bytes that are not payloads of the expected layout (wrong length or header)."""


@dataclass(frozen=True)
class CdrLayout:
    """Where each field of one message type sits in its CDR payload.

    ``wire`` is the structured dtype of one whole payload (header included); ``rows`` is the
    schema's packed row dtype that callers use.  Field names are the same in both.
    """

    name: str
    fields: tuple[Field, ...]
    rows: np.dtype
    wire: np.dtype
    # runs of fields that are back to back in both dtypes, as (first field, row offset, bytes):
    # each run is copied as one opaque block instead of field by field (3 copies, not 20)
    spans: tuple[tuple[str, int, int], ...] = ()

    @property
    def size(self) -> int:
        return self.wire.itemsize

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)


def _align(offset: int, alignment: int) -> int:
    return (offset + alignment - 1) // alignment * alignment


def build_layout(name: str, fields: tuple[Field, ...], rows: np.dtype) -> CdrLayout:
    names, formats, offsets = [HEADER_FIELD], [np.dtype(("u1", (HEADER_SIZE,)))], [0]
    body = 0
    for f in fields:
        prim = f.numpy_type.newbyteorder("<")
        body = _align(body, prim.itemsize)
        names.append(f.name)
        formats.append(np.dtype((prim, (f.count,))) if f.count > 1 else prim)
        offsets.append(HEADER_SIZE + body)
        body += prim.itemsize * f.count
    wire = np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": HEADER_SIZE + body}
    )
    spans = _spans(fields, rows, wire)
    return CdrLayout(name=name, fields=fields, rows=rows, wire=wire, spans=spans)


def _spans(fields: tuple[Field, ...], rows: np.dtype, wire: np.dtype) -> tuple:
    """Group fields contiguous in both layouts; none if a byte copy would not be exact."""
    spans: list[list] = []
    prev_end = None
    for f in fields:
        rtype, roff = rows.fields[f.name]
        wtype, woff = wire.fields[f.name]
        same = rtype.base.str == wtype.base.str and rtype.shape == wtype.shape
        if (
            not same
            or rtype.base.byteorder == ">"
            or (rtype.base.byteorder == "=" and np.little_endian is False)
        ):
            return ()
        if prev_end is not None and prev_end == (roff, woff):
            spans[-1][2] += rtype.itemsize
        else:
            spans.append([f.name, roff, rtype.itemsize])
        prev_end = (roff + rtype.itemsize, woff + wtype.itemsize)
    return tuple((name, off, size) for name, off, size in spans)


@functools.lru_cache(maxsize=256)
def _block_dtype(offset: int, nbytes: int, itemsize: int) -> np.dtype:
    return np.dtype(
        {"names": ["b"], "formats": [f"V{nbytes}"], "offsets": [offset], "itemsize": itemsize}
    )


def field_bytes(arr: np.ndarray, offset: int, nbytes: int) -> np.ndarray:
    """``nbytes`` at ``offset`` of every element of a structured array, as one void field: a
    copy of it moves whole blocks (faster than copying a float field of a wide record)."""
    return arr.view(_block_dtype(offset, nbytes, arr.dtype.itemsize))["b"]


def copy_fields(dst: np.ndarray, src: np.ndarray, layout: CdrLayout) -> None:
    """Every schema field of ``src`` into ``dst``; one of them must be packed rows."""
    if layout.spans and layout.rows in (dst.dtype, src.dtype):
        to_rows = dst.dtype == layout.rows
        other = src if to_rows else dst
        for name, row_off, nbytes in layout.spans:
            off = other.dtype.fields[name][1]
            dst_off, src_off = (row_off, off) if to_rows else (off, row_off)
            field_bytes(dst, dst_off, nbytes)[...] = field_bytes(src, src_off, nbytes)
        return
    for name in layout.names:
        dst[name] = src[name]


@dataclass(frozen=True)
class Gather:
    """How each payload of a block is assembled from its source row (message_records.py):
    ``size`` bytes, ``prefix`` first, then ``spans`` rows of (source offset, payload offset,
    bytes)."""

    size: int
    prefix: np.ndarray  # uint8
    spans: np.ndarray  # (k, 3) int64


def gather(layout: CdrLayout) -> Gather | None:
    """How ``message_records`` writes this layout's payloads straight from packed rows (the
    header, then the spans), or None where a byte copy would not be exact (``encode`` then)."""
    if not layout.spans:
        return None
    spans = [(row_off, layout.wire.fields[name][1], nbytes)
             for name, row_off, nbytes in layout.spans]
    return Gather(layout.size, np.frombuffer(ENCAPSULATION, np.uint8).copy(),
                  np.array(spans, dtype=np.int64))


@functools.cache
def step_layout(hidden_units: int = N_HIDDEN) -> CdrLayout:
    """The /step layout of a network of ``hidden_units`` hidden units (schema.step_fields)."""
    return build_layout(SCHEMA_NAME, step_fields(hidden_units), step_dtype(hidden_units))


STEP_LAYOUT = step_layout()
TRIAL_LAYOUT = build_layout(TRIAL_SCHEMA_NAME, TRIAL_FIELDS, TRIAL_DTYPE)


def encode(rows: np.ndarray, layout: CdrLayout) -> np.ndarray:
    """Rows of ``layout.rows`` → ``(n, layout.size)`` uint8, one CDR payload per row."""
    rows = np.asarray(rows)
    if rows.ndim == 0:
        rows = rows.reshape(1)
    if rows.dtype != layout.rows:
        raise TypeError(f"expected {layout.name} rows of dtype {layout.rows}, got {rows.dtype}")
    out = np.zeros(len(rows), dtype=layout.wire)
    out[HEADER_FIELD] = np.frombuffer(ENCAPSULATION, dtype=np.uint8)
    copy_fields(out, rows, layout)
    return out.view(np.uint8).reshape(len(rows), layout.size)


Buffer = bytes | bytearray | memoryview | np.ndarray


def wire_view(payloads: Buffer, layout: CdrLayout) -> np.ndarray:
    """Zero-copy structured view of concatenated equal-length payloads, header checked."""
    if isinstance(payloads, np.ndarray):
        buf = np.ascontiguousarray(payloads).reshape(-1).view(np.uint8)
    else:
        buf = np.frombuffer(payloads, dtype=np.uint8)
    if buf.size % layout.size:
        raise CdrError(
            f"{buf.size} bytes is not a whole number of {layout.size}-byte {layout.name} payloads"
        )
    wire = buf.view(layout.wire)
    if wire.size and not (wire[HEADER_FIELD] == np.frombuffer(ENCAPSULATION, np.uint8)).all():
        raise CdrError(f"{layout.name} payload without the CDR little-endian header 00 01 00 00")
    return wire


def to_rows(wire: np.ndarray, layout: CdrLayout) -> np.ndarray:
    """Copy a structured wire view (from ``wire_view`` or a record view) into packed rows."""
    rows = np.empty(len(wire), dtype=layout.rows)
    copy_fields(rows, wire, layout)
    return rows


def decode(payloads: Buffer, layout: CdrLayout) -> np.ndarray:
    """Concatenated CDR payloads → rows of ``layout.rows`` (a copy, independent of the input)."""
    return to_rows(wire_view(payloads, layout), layout)


def encode_string(text: str) -> bytes:
    """``std_msgs/msg/String`` in CDR: uint32 length counting the NUL, the bytes, the NUL."""
    data = text.encode("utf-8")
    return ENCAPSULATION + (len(data) + 1).to_bytes(4, "little") + data + b"\x00"


def decode_string(payload: bytes | memoryview) -> str:
    payload = bytes(payload)
    if len(payload) < HEADER_SIZE + 4 or payload[:HEADER_SIZE] != ENCAPSULATION:
        raise CdrError("not a CDR little-endian std_msgs/msg/String payload")
    n = int.from_bytes(payload[HEADER_SIZE : HEADER_SIZE + 4], "little")
    body = payload[HEADER_SIZE + 4 : HEADER_SIZE + 4 + n]
    if len(body) != n or n == 0 or body[-1] != 0:
        raise CdrError("truncated std_msgs/msg/String payload")
    return body[:-1].decode("utf-8")
