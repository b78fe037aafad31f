"""Reading a log back into numpy arrays, fast, and whether or not the run that wrote it finished.

mcap's ``iter_messages`` makes a Python object per message (~100k msg/s here); analysis wants a
million-step replication in a second.  So this walks the file's records itself: each chunk is
decompressed once, the /step Message records inside it (all the same length) are found by a
compiled walk, and their fields are copied by a compiled copy straight into the packed rows
(logging/walk.py).  Python touches a chunk and a trial, never a step.  The Python walk below
(``walk_records``, vectorised over runs of steps) is the kernel's reference, and reads any chunk
the kernel leaves to it: one that holds other records, or is damaged.

The walk is front to back over the data section and never needs the summary, which is why a file
whose writer was SIGKILLed reads up to its last complete chunk (with an ``IncompleteLogWarning``).

Verification (on unless asked not to): a finished file's data section CRC (every byte before
its Data End record, the metadata included) and summary CRC are checked, ~10 % of the read;
that covers every chunk too, so chunk CRCs are checked only in a file that has no data section
CRC, e.g. one that was never finished.
"""

from __future__ import annotations

import mmap
import os
import struct
import traceback
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from mcap.opcode import Opcode

from grounding.core import inputs
from grounding.logging import cdr, schema, walk
from grounding.logging.errors import IncompleteLogWarning, LogFormatError
from grounding.logging.integrity import Ending, checked_ending
from grounding.logging.mcap_layout import MAGIC, MESSAGE_HEADER, RECORD_PREFIX
from grounding.logging.records import Records, cut_before_metadata, metadata, string
from grounding.logging.writer import (
    ROBOT_TOPIC,
    SCHEMA_RECORD,
    STEP_TOPIC,
    TRIAL_TOPIC,
    schema_words,
)

# What damaged bytes make the decoders raise (zstd, lz4, struct and numpy have no common base)
_DAMAGE = (struct.error, ValueError, IndexError, OverflowError, RuntimeError, zstandard.ZstdError)
_RUN_WINDOW = 1024  # step records in the first vectorised look-ahead (a trial is ~100)
_u16 = struct.Struct("<H").unpack_from
_u32 = struct.Struct("<I").unpack_from
_u64 = struct.Struct("<Q").unpack_from


@dataclass
class LogData:
    """One replication's log.  ``steps``/``trials`` are STEP_DTYPE/TRIAL_DTYPE rows."""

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


def step_length(layout: cdr.CdrLayout) -> int:
    """A /step Message record's body length (the whole record: RECORD_PREFIX more)."""
    return MESSAGE_HEADER - RECORD_PREFIX + layout.size


_LOG_TIME = MESSAGE_HEADER - 16  # a Message record's log time, from the record's start
_RUN_HEAD = np.dtype(
    {
        "names": ["opcode", "record_length", "channel_id"],
        "formats": ["u1", "<u8", "<u2"],
        "offsets": [0, 1, 9],
        "itemsize": RECORD_PREFIX + 2,
    }
)


def step_rows(u8: np.ndarray, starts: np.ndarray, layout: cdr.CdrLayout) -> walk.Block:
    """The /step rows whose Message records start at ``starts`` of ``u8`` (plain numpy: the
    reference walk's and a lone message's; ``walk.index`` finds the same in a kernel)."""
    pos = starts + MESSAGE_HEADER
    times = walk.copy_reference(u8, starts, _LOG_TIME, 8).view("<u8").reshape(len(starts))
    header = np.frombuffer(cdr.ENCAPSULATION, np.uint8)
    ok = bool((walk.copy_reference(u8, pos, 0, cdr.HEADER_SIZE) == header).all())
    return walk.Block(layout, u8, pos, times.astype(np.uint64), ok)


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
        self.step_blocks: list[walk.Block] = []  # the /step rows of each chunk
        self.trial_payloads: list[bytes] = []
        self.trial_times: list[int] = []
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

    def message(self, buf, pos: int, end: int) -> None:
        cid = _u16(buf, pos)[0]
        if cid == self.trial_channel:
            self.trial_times.append(_u64(buf, pos + 6)[0])
            self.trial_payloads.append(bytes(buf[pos + MESSAGE_HEADER - RECORD_PREFIX : end]))
        elif cid == self.robot_channel and self.urdf is None:
            self.urdf = cdr.decode_string(buf[pos + MESSAGE_HEADER - RECORD_PREFIX : end])
        elif cid == self.step_channel:  # a lone step outside a chunk (not written by us)
            if end - pos != step_length(self.step_layout):
                raise self.fail("/step message of the wrong length (another schema version?)")
            record = np.frombuffer(bytes(buf[pos - RECORD_PREFIX : end]), np.uint8)
            self.step_blocks.append(step_rows(record, np.zeros(1, np.int64), self.step_layout))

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
        self.step_blocks.append(self.chunk_records(data))
        self.chunks += 1

    def index(self, data: bytes) -> walk.Indexed | None:
        """The compiled walk over a decompressed chunk (it holds no state: a read-ahead
        thread runs it, and ``chunk_records`` takes what it found)."""
        return walk.index(np.frombuffer(data, np.uint8), self.step_channel,
                          step_length(self.step_layout))

    def chunk_records(self, data: bytes, indexed: walk.Indexed | None = None) -> walk.Block:
        """A decompressed chunk's /step rows; its other messages are taken in (``message``).
        ``indexed``: ``index(data)`` if a thread ran it already."""
        if indexed is None or indexed.channel != self.step_channel:
            indexed = self.index(data)
        if indexed is None:
            return self.walk_records(data)
        for body, end in indexed.others.tolist():
            self.message(data, body, end)
        return walk.Block(self.step_layout, np.frombuffer(data, np.uint8), indexed.pos,
                          indexed.log_time, indexed.headers_ok)

    def walk_records(self, data: bytes) -> walk.Block:
        """``chunk_records`` in Python: the reference of ``walk.index``, and the walk of any
        chunk it leaves alone, whose damage this names."""
        n = len(data)
        u8 = np.frombuffer(data, dtype=np.uint8)
        runs: list[np.ndarray] = [np.zeros(0, np.int64)]
        body = step_length(self.step_layout)
        size = RECORD_PREFIX + body
        p = 0
        while p < n:
            if p + RECORD_PREFIX > n:
                raise self.fail("chunk ends inside a record header")
            op, length = data[p], _u64(data, p + 1)[0]
            end = p + RECORD_PREFIX + length
            if end > n:
                raise self.fail("record runs past the end of its chunk")
            if op == Opcode.MESSAGE and _u16(data, p + RECORD_PREFIX)[0] == self.step_channel:
                if length != body:
                    raise self.fail(
                        f"/step message of {length - 22} bytes, expected "
                        f"{self.step_layout.size} (another schema version?)"
                    )
                m = self._run_length(data, p)
                runs.append(np.arange(p, p + m * size, size, dtype=np.int64))
                p += m * size
                continue
            if op == Opcode.MESSAGE:
                self.message(data, p + RECORD_PREFIX, end)
            elif op == Opcode.SCHEMA:
                self.schema(data, p + RECORD_PREFIX)
            elif op == Opcode.CHANNEL:
                self.channel(data, p + RECORD_PREFIX)
            p = end
        return step_rows(u8, np.concatenate(runs), self.step_layout)

    def _run_length(self, data: bytes, p: int) -> int:
        """How many /step records follow back to back from ``p`` (at least 1)."""
        size = RECORD_PREFIX + step_length(self.step_layout)
        total = (len(data) - p) // size
        done, window = 0, _RUN_WINDOW
        while done < total:
            k = min(window, total - done)
            window = min(2 * window, 1 << 14)
            head = np.ndarray((k,), _RUN_HEAD, buffer=data, offset=p + done * size, strides=(size,))
            ok = (
                (head["opcode"] == Opcode.MESSAGE)
                & (head["record_length"] == size - RECORD_PREFIX)
                & (head["channel_id"] == self.step_channel)
            )
            if ok.all():
                done += k
            else:
                return done + int(ok.argmin())
        return done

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


def _gather_steps(walker: _Walk) -> tuple[np.ndarray, np.ndarray]:
    """The /step rows of every chunk into one packed STEP_DTYPE array, copied by the kernel
    run by run of fields (cdr's spans: the fields back to back in both layouts)."""
    blocks = walker.step_blocks
    total = sum(len(b) for b in blocks)
    layout = walker.step_layout
    steps = np.empty(total, layout.rows)
    times = np.empty(total, np.uint64)
    if not all(block.headers_ok for block in blocks):
        raise walker.fail("a /step payload lacks the CDR little-endian header 00 01 00 00")
    if blocks and not layout.spans:  # a big-endian host: fields converted, not copied
        for name, column in walk.gather(blocks, list(layout.names)).items():
            steps[name] = column
    rows = walk.byte_rows(steps)
    copier = walk.Copier([layout.wire.fields[name][1] for name, _, _ in layout.spans],
                         [rows[:, at : at + nbytes] for _, at, nbytes in layout.spans])
    a = 0
    for block in blocks:
        copier.copy(block.buf, block.pos, a)
        times[a : a + len(block)] = block.log_time
        a += len(block)
    return steps, times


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


def read_log(path: str | os.PathLike, *, verify: bool = True) -> LogData:
    """Read one log into arrays.  Warns (IncompleteLogWarning) and sets ``complete=False`` for a
    file that was never finished; raises LogFormatError for anything that is not a log of this
    schema version, or is damaged.  ``verify`` checks the CRCs (see the module's docstring);
    without it, damage is still caught where zstd's frame checksum or the parse catches it.
    """
    path = Path(path)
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
                end = checked_ending(view, path, verify=verify)
                # a data section CRC covers every chunk; without one each chunk's is checked
                walker.verify_chunks = verify and not (end.data_end >= 0 and end.data_crc)
                walker.run(view, end)
            except Exception as exc:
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

    steps, step_times = _gather_steps(walker)
    check_order(path, steps["step"], STEP_TOPIC, "step")
    if any(len(p) != cdr.TRIAL_LAYOUT.size for p in walker.trial_payloads):
        raise walker.fail("a /trial message has the wrong length (another schema version?)")
    trials = cdr.decode(b"".join(walker.trial_payloads), cdr.TRIAL_LAYOUT)
    check_order(path, trials["first_step"], TRIAL_TOPIC, "first_step")
    trial_times = np.asarray(walker.trial_times, dtype=np.uint64)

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
