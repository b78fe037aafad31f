"""Reading a log back into numpy arrays, fast, and whether or not the run that wrote it finished.

mcap's ``iter_messages`` makes a Python object per message; analysis wants a million-step
replication in a second.  So this walks the file's records itself and decompresses each chunk
once.  Our writer's chunks hold one channel's records of one length each: such a chunk's rows
are one ``np.frombuffer`` over a structured dtype (logging/chunk_rows.py), checked record by
record to be that layout, and copied into the packed rows a few runs of fields at a time.
Python touches a chunk, never a step or a trial.  Any other chunk (a foreign writer's, with
channels mixed, or one that does not check) is walked by the general walker
(``records.walk_chunk``), which finds the same rows or says what is wrong.

The walk is front to back over the data section and never needs the summary, which is why a file
whose writer was SIGKILLed reads up to its last complete chunk (with an ``IncompleteLogWarning``).

Verification (on unless asked not to): a finished file's data section CRC (every byte before
its Data End record, the metadata included) and summary CRC are checked; that covers every
chunk too, so chunk CRCs are checked only in a file that has no data section CRC, e.g. one
that was never finished.
"""

from __future__ import annotations

import mmap
import os
import struct
import traceback
import warnings
import zlib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from mcap.opcode import Opcode

from grounding.core import inputs
from grounding.logging import cdr, chunk_rows, schema
from grounding.logging.errors import IncompleteLogWarning, LogFormatError
from grounding.logging.integrity import Ending, checked_ending
from grounding.logging.log_names import (
    ROBOT_TOPIC,
    SCHEMA_RECORD,
    STEP_TOPIC,
    TRIAL_TOPIC,
    schema_words,
)
from grounding.logging.mcap_layout import MAGIC, MESSAGE_HEADER, RECORD_PREFIX
from grounding.logging.records import Records, cut_before_metadata, metadata, string, walk_chunk

# What damaged bytes make the decoders raise (zstd, lz4, struct and numpy have no common base)
_DAMAGE = (struct.error, ValueError, IndexError, OverflowError, RuntimeError, zstandard.ZstdError)
_u16 = struct.Struct("<H").unpack_from
_u32 = struct.Struct("<I").unpack_from
_u64 = struct.Struct("<Q").unpack_from


@dataclass
class LogData:
    """One replication's log.  ``steps``/``trials`` are STEP_DTYPE/TRIAL_DTYPE rows (``steps``:
    only the fields asked for, if ``read_log`` was given ``fields``)."""

    path: Path
    steps: np.ndarray
    step_log_time_ns: np.ndarray
    trials: np.ndarray
    trial_log_time_ns: np.ndarray
    metadata: dict[str, dict[str, str]]
    urdf: str
    words: list[str]
    complete: bool
    chunks: int = 0
    notes: list[str] = field(default_factory=list)
    why: str = ""  # why the log is not complete (its end: logging/integrity.py)
    damage: str = ""  # what is wrong with its end, read anyway with verify=False


class _Walk:
    """State of one front-to-back pass over a file's records."""

    def __init__(self, path: Path, verify_chunks: bool):
        self.path = path
        self.verify_chunks = verify_chunks
        self.schemas: dict[int, str] = {}
        self.step_channel = -1
        self.trial_channel = -1
        self.robot_channel = -1
        self.metadata: dict[str, dict[str, str]] = {}
        # the /step and /trial rows of each chunk (chunk_rows.record_dtype)
        self.step_rows: list = []  # record rows (the whole read)
        self.selection: chunk_rows.Selection | None = None  # or only read_log's fields
        self.trial_rows: list[np.ndarray] = []
        self.urdf: str | None = None
        self.chunks = 0
        self.version_checked = False
        # the /step layout the log's schema record says (its network's hidden units)
        self.step_layout = cdr.STEP_LAYOUT

    def fail(self, why: str) -> LogFormatError:
        return LogFormatError(f"{self.path}: {why}")

    # -- records ----------------------------------------------------------------------------

    def schema(self, buf, pos: int) -> None:
        sid = _u16(buf, pos)[0]
        self.schemas[sid], _ = string(buf, pos + 2)

    def channel(self, buf, pos: int) -> None:
        cid, sid = _u16(buf, pos)[0], _u16(buf, pos + 2)[0]
        topic, p = string(buf, pos + 4)
        encoding, _ = string(buf, p)
        name = self.schemas.get(sid, "")
        expected = {
            STEP_TOPIC: schema.SCHEMA_NAME,
            TRIAL_TOPIC: schema.TRIAL_SCHEMA_NAME,
            ROBOT_TOPIC: "std_msgs/msg/String",
        }
        if topic in expected:
            if name != expected[topic] or encoding != "cdr":
                raise self.fail(f"channel {topic} has schema {name!r} / encoding {encoding!r}")
            setattr(
                self,
                {
                    STEP_TOPIC: "step_channel",
                    TRIAL_TOPIC: "trial_channel",
                    ROBOT_TOPIC: "robot_channel",
                }[topic],
                cid,
            )

    def metadata_record(self, buf, pos: int) -> None:
        name, record = metadata(buf, pos)
        self.metadata[name] = record

    def check_version(self, cut: str = "") -> None:
        """The log's schema version, once; ``cut``: why the file ended early, if it did."""
        if self.version_checked:
            return
        record = self.metadata.get(SCHEMA_RECORD)
        if record is None and cut:
            raise cut_before_metadata(self.path, cut)
        if record is None:
            raise self.fail(f"an MCAP file but not a grounding log (no {SCHEMA_RECORD!r} metadata)")
        found = record.get("version")
        if found != str(schema.SCHEMA_VERSION):
            raise self.fail(
                f"log schema version {found}, this reader knows version {schema.SCHEMA_VERSION}"
            )
        hidden = record.get("hidden_units", str(schema.N_HIDDEN))
        if not hidden.isdigit() or not 0 < int(hidden) <= 1 << 12:
            raise self.fail(f"its schema record says {hidden!r} hidden units")
        self.step_layout = cdr.step_layout(int(hidden))
        self.version_checked = True

    def layouts(self) -> dict[int, cdr.CdrLayout]:
        """The layouts of the channels whose messages are rows: /step's and /trial's."""
        out = {}
        if self.step_channel >= 0:
            out[self.step_channel] = self.step_layout
        if self.trial_channel >= 0:
            out[self.trial_channel] = cdr.TRIAL_LAYOUT
        return out

    def topic(self, channel: int) -> str:
        return STEP_TOPIC if channel == self.step_channel else TRIAL_TOPIC

    def message(self, buf, pos: int, end: int) -> None:
        """A Message record outside any chunk (not written by us), or one of a channel whose
        messages are not rows, found in a chunk."""
        cid = _u16(buf, pos)[0]
        if cid == self.robot_channel and self.urdf is None:
            self.urdf = cdr.decode_string(buf[pos + MESSAGE_HEADER - RECORD_PREFIX : end])
        layout = self.layouts().get(cid)
        if layout is None:
            return
        if end - pos != chunk_rows.body_length(layout):
            raise self.fail(f"{self.topic(cid)} message of the wrong length (another schema "
                            "version?)")
        record = bytes(buf[pos - RECORD_PREFIX : end])
        self.keep(cid, chunk_rows.gathered(record, np.zeros(1, np.int64), layout))

    def keep(self, channel: int, rows: np.ndarray) -> None:
        if not chunk_rows.headers_ok(rows):
            raise self.fail(f"a {self.topic(channel)} payload lacks the CDR little-endian "
                            "header 00 01 00 00")
        if channel != self.step_channel:
            self.trial_rows.append(rows)
        elif self.selection is None:
            self.step_rows.append(rows)
        else:
            self.selection.add(rows)

    def early_version_check(self) -> None:
        """The version, as soon as the metadata that holds it has been seen (this project's
        writer puts it before any chunk; another may put it after them: then at the end)."""
        if SCHEMA_RECORD in self.metadata:
            self.check_version()

    def chunk(self, buf, pos: int, end: int) -> None:
        self.early_version_check()
        size, crc = _u64(buf, pos + 16)[0], _u32(buf, pos + 24)[0]
        compression, p = string(buf, pos + 28)
        n = _u64(buf, p)[0]
        body = buf[p + 8 : p + 8 + n]
        if p + 8 + n > end:
            raise self.fail("chunk record longer than its stated length")
        if compression == "zstd":
            data = zstandard.ZstdDecompressor().decompress(body, max_output_size=size)
        elif compression == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(body)
        elif compression == "":
            data = bytes(body)
        else:
            raise self.fail(f"unknown chunk compression {compression!r}")
        if len(data) != size:
            raise self.fail(f"chunk decompressed to {len(data)} bytes, expected {size}")
        if self.verify_chunks and crc and zlib.crc32(data) != crc:
            raise self.fail(f"damaged log: the chunk at offset {pos - RECORD_PREFIX} does not "
                            "match its CRC (read it unchecked with --no-verify)")
        self.rows_of(data)
        self.chunks += 1

    def rows_of(self, data, found: tuple[int, np.ndarray] | None = None) -> None:
        """A decompressed chunk's rows, kept (``step_rows``, ``trial_rows``), and its other
        records taken in.  ``found``: ``chunk_rows.strided(data, ...)`` if a thread ran it."""
        layouts = self.layouts()
        if found is None:
            found = chunk_rows.strided(data, layouts)
        if found is not None:
            self.keep(*found)
            return
        fixed = {c: chunk_rows.body_length(layout) for c, layout in layouts.items()}

        def other(op: int, body: int, end: int) -> None:
            if op == Opcode.MESSAGE:
                self.message(data, body, end)
            elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
                (self.schema if op == Opcode.SCHEMA else self.channel)(data, body)
                self.early_version_check()
                fixed.update({c: chunk_rows.body_length(layout)
                              for c, layout in self.layouts().items()})

        try:
            starts = walk_chunk(data, fixed, other)
        except ValueError as e:
            raise self.fail(str(e)) from None
        for channel, at in starts.items():
            self.keep(channel, chunk_rows.gathered(data, at, self.layouts()[channel]))

    # -- the file ---------------------------------------------------------------------------

    def run(self, buf, ending: Ending) -> None:
        """Walk the data section, up to its Data End record (``ending``: how it ends)."""
        records = Records(buf)
        for op, body, end in records:
            if op == Opcode.CHUNK:
                self.chunk(buf, body, end)
            elif op == Opcode.SCHEMA:
                self.schema(buf, body)
            elif op == Opcode.CHANNEL:
                self.channel(buf, body)
            elif op == Opcode.METADATA:
                self.metadata_record(buf, body)
            elif op == Opcode.MESSAGE:
                self.early_version_check()
                self.message(buf, body, end)
        self.check_version("" if records.complete else ending.why or records.why)


def chunk_room(buf) -> int:
    """The bytes a file's chunks say they decompress to: room for every row they can hold."""
    room = 0
    for op, body, end in Records(buf):
        if op == Opcode.CHUNK and end - body >= 24:  # one too short to say is the walk's error
            room += _u64(buf, body + 16)[0]
    return room


def check_order(path, values: np.ndarray, topic: str, field: str, last: int = -1) -> int:
    """A log's step (or trial) numbers, which only go up through a file (a duplicated or
    moved chunk is damage, not data); LogFormatError where one does not.  ``last``: the
    number before the first (the previous chunk's last).  Returns the last number."""
    v = values.astype(np.int64)
    if not len(v):
        return last
    back = np.flatnonzero(np.diff(np.concatenate([[last], v])) <= 0)
    if len(back):
        i = int(back[0])
        before = last if i == 0 else int(v[i - 1])
        raise LogFormatError(f"{path}: damaged log: its {topic} {field} numbers go back "
                             f"({int(v[i])} after {before}, at row {i}): a chunk is repeated "
                             "or out of order")
    return int(v[-1])


def unfinished_note(path, end: Ending, read: str) -> str:
    """The warning of a log that was never finished (or, read with --no-verify, whose end is
    damaged): what its end is, what was read, and what could be checked."""
    if end.damage:
        return f"{path}: damaged log read unchecked (--no-verify): {end.damage}: {read}"
    checked = ("its data section CRC was checked, metadata included" if end.data_end >= 0
               else "an unfinished log has no data section CRC: its metadata is unchecked")
    return f"{path}: log was never finished ({end.why}; a killed run?): {read} ({checked})"


def read_log(path: str | os.PathLike, *, verify: bool = True,
             fields: Iterable[str] | None = None) -> LogData:
    """Read one log into arrays.  Warns (IncompleteLogWarning) and sets ``complete=False`` for a
    file that was never finished; raises LogFormatError for anything that is not a log of this
    schema version, or is damaged.  ``verify`` checks the CRCs (see the module's docstring);
    without it, damage is still caught where zstd's frame checksum or the parse catches it.
    ``fields``: the /step fields to keep (``step`` always), in a packed dtype of their own;
    every chunk is still read and checked.
    """
    path = Path(path)
    if fields is not None:
        fields = ("step", *(f for f in dict.fromkeys(fields) if f != "step"))
        unknown = sorted(set(fields) - {f.name for f in schema.STEP_FIELDS})
        if unknown:
            raise ValueError(f"unknown step fields {unknown}")
    try:
        f = open(inputs.open_regular(path, "log"), "rb")  # noqa: SIM115
    except inputs.InputError as e:
        raise LogFormatError(str(e)) from None
    with f:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise LogFormatError(f"{path}: not an MCAP file")
        # mapped, not read: the chunks are decompressed straight from the page cache
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
            view = memoryview(mapped)
            walker = _Walk(path, verify_chunks=verify)
            error = None
            try:
                if fields is not None:
                    walker.selection = chunk_rows.Selection(fields, chunk_room(view))
                end = checked_ending(view, path, verify=verify)
                # a data section CRC covers every chunk; without one each chunk's is checked
                walker.verify_chunks = verify and not (end.data_end >= 0 and end.data_crc)
                walker.run(view, end)
            except BaseException as exc:  # a Ctrl-C too: raised below, once the map is closed
                # the failing frames hold slices of the map, which could then not be closed
                traceback.clear_frames(exc.__traceback__)
                if isinstance(exc, LogFormatError):
                    error = exc
                elif isinstance(exc, _DAMAGE):
                    error = walker.fail(f"damaged log ({type(exc).__name__}: {exc})")
                else:  # a bug of ours, not damage: raised as it is, below
                    error = exc
            finally:
                view.release()
    if error is not None:
        raise error

    if fields is None:
        steps, step_times = chunk_rows.packed(walker.step_rows, walker.step_layout)
    else:
        steps, step_times = walker.selection.result(walker.step_layout)
    check_order(path, steps["step"], STEP_TOPIC, "step")
    trials, trial_times = chunk_rows.packed(walker.trial_rows, cdr.TRIAL_LAYOUT)
    check_order(path, trials["first_step"], TRIAL_TOPIC, "first_step")

    try:
        words = schema_words(walker.metadata[SCHEMA_RECORD])
    except ValueError as e:
        raise walker.fail(f"its {SCHEMA_RECORD!r} metadata {e}") from None
    notes = []
    if not end.complete:
        note = unfinished_note(path, end, f"read {len(steps)} steps and {len(trials)} trials "
                                          f"from {walker.chunks} complete chunks")
        notes.append(note)
        warnings.warn(note, IncompleteLogWarning, stacklevel=2)
    return LogData(
        path=path,
        steps=steps,
        step_log_time_ns=step_times,
        trials=trials,
        trial_log_time_ns=trial_times,
        metadata=walker.metadata,
        urdf=walker.urdf or "",
        words=words,
        complete=end.complete,
        chunks=walker.chunks,
        notes=notes,
        why=end.why,
        damage=end.damage,
    )
