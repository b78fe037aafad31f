"""Reading a log back into numpy arrays, fast, and whether or not the run that wrote it finished.

mcap's ``iter_messages`` makes a Python object per message (~100k msg/s here); analysis wants a
million-step replication in a second.  So this walks the file's records itself: each chunk is
decompressed once, and the /step Message records inside it — all the same length — are found in
runs with vectorised header checks and decoded by viewing the bytes as one structured dtype.
Python touches a chunk, a run of steps and a trial, never a step.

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

from grounding.logging import cdr, schema
from grounding.logging.errors import IncompleteLogWarning, LogFormatError
from grounding.logging.mcap_layout import MAGIC, MESSAGE_HEADER, RECORD_PREFIX, message_record_dtype
from grounding.logging.records import (
    Finish,
    Records,
    cut_before_metadata,
    finish,
    metadata,
    string,
    verify_finished,
)
from grounding.logging.writer import ROBOT_TOPIC, SCHEMA_RECORD, STEP_TOPIC, TRIAL_TOPIC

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


def _embedded(layout: cdr.CdrLayout) -> np.dtype:
    """A whole Message record whose payload is ``layout``: header fields + the CDR fields."""
    rec = message_record_dtype(layout.size)
    names = [n for n in rec.names if n != "payload"]
    wire = layout.wire
    return np.dtype(
        {
            "names": names + list(wire.names),
            "formats": [rec.fields[n][0] for n in names] + [wire.fields[n][0] for n in wire.names],
            "offsets": [rec.fields[n][1] for n in names]
            + [MESSAGE_HEADER + wire.fields[n][1] for n in wire.names],
            "itemsize": rec.itemsize,
        }
    )


_STEP_RECORD = _embedded(cdr.STEP_LAYOUT)
_STEP_RECORD_SIZE = _STEP_RECORD.itemsize
_RUN_HEAD = np.dtype(
    {
        "names": ["opcode", "record_length", "channel_id"],
        "formats": ["u1", "<u8", "<u2"],
        "offsets": [0, 1, 9],
        "itemsize": RECORD_PREFIX + 2,
    }
)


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
        self.step_blocks: list[np.ndarray] = []  # _STEP_RECORD views of runs of /step records
        self.trial_payloads: list[bytes] = []
        self.trial_times: list[int] = []
        self.urdf: str | None = None
        self.chunks = 0
        self.version_checked = False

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
        self.version_checked = True

    def message(self, buf, pos: int, end: int) -> None:
        cid = _u16(buf, pos)[0]
        if cid == self.trial_channel:
            self.trial_times.append(_u64(buf, pos + 6)[0])
            self.trial_payloads.append(bytes(buf[pos + MESSAGE_HEADER - RECORD_PREFIX : end]))
        elif cid == self.robot_channel and self.urdf is None:
            self.urdf = cdr.decode_string(buf[pos + MESSAGE_HEADER - RECORD_PREFIX : end])
        elif cid == self.step_channel:  # a lone step outside a chunk (not written by us)
            if end - pos + RECORD_PREFIX != _STEP_RECORD_SIZE:
                raise self.fail("/step message of the wrong length (another schema version?)")
            record = buf[pos - RECORD_PREFIX : end]
            self.step_blocks.append(np.frombuffer(bytes(record), _STEP_RECORD))

    def chunk(self, buf, pos: int, end: int) -> None:
        self.check_version()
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
        self.chunk_records(data)
        self.chunks += 1

    def chunk_records(self, data: bytes) -> None:
        n = len(data)
        u8 = np.frombuffer(data, dtype=np.uint8)
        runs: list[np.ndarray] = []
        size, body = _STEP_RECORD_SIZE, _STEP_RECORD_SIZE - RECORD_PREFIX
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
                        f"{cdr.STEP_LAYOUT.size} (another schema version?)"
                    )
                m = self._run_length(data, p)
                runs.append(u8[p : p + m * size])
                p += m * size
                continue
            if op == Opcode.MESSAGE:
                self.message(data, p + RECORD_PREFIX, end)
            elif op == Opcode.SCHEMA:
                self.schema(data, p + RECORD_PREFIX)
            elif op == Opcode.CHANNEL:
                self.channel(data, p + RECORD_PREFIX)
            p = end
        self.step_blocks.extend(run.view(_STEP_RECORD) for run in runs)

    def _run_length(self, data: bytes, p: int) -> int:
        """How many /step records follow back to back from ``p`` (at least 1)."""
        size = _STEP_RECORD_SIZE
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

    def run(self, buf, end: Finish | None) -> tuple[bool, str]:
        """Walk the data section (``end``: the finished file's CRCs, checked first); returns
        (complete, why not)."""
        if end is not None:
            verify_finished(buf, self.path, end)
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
                self.check_version()
                self.message(buf, body, end)
        self.check_version("" if records.complete else records.why)
        return records.complete, records.why


def _gather_steps(walk: _Walk) -> tuple[np.ndarray, np.ndarray]:
    """Copy the per-chunk record views into one packed STEP_DTYPE array (one copy per field)."""
    blocks = walk.step_blocks
    total = sum(len(b) for b in blocks)
    steps = np.empty(total, schema.STEP_DTYPE)
    times = np.empty(total, np.uint64)
    header = np.frombuffer(cdr.ENCAPSULATION, np.uint8)
    a = 0
    for block in blocks:
        b = a + len(block)
        if not (block["_cdr_encapsulation"] == header).all():
            raise walk.fail("a /step payload lacks the CDR little-endian header 00 01 00 00")
        times[a:b] = block["log_time"]
        cdr.copy_fields(steps[a:b], block, cdr.STEP_LAYOUT)
        a = b
    return steps, times


def read_log(path: str | os.PathLike, *, verify: bool = True) -> LogData:
    """Read one log into arrays.  Warns (IncompleteLogWarning) and sets ``complete=False`` for a
    file that was never finished; raises LogFormatError for anything that is not a log of this
    schema version, or is damaged.  ``verify`` checks the CRCs (see the module's docstring);
    without it, damage is still caught where zstd's frame checksum or the parse catches it.
    """
    path = Path(path)
    try:
        f = open(path, "rb")  # noqa: SIM115
    except OSError as e:
        raise LogFormatError(f"cannot read log {path}: {e.strerror}") from None
    with f:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise LogFormatError(f"{path}: not an MCAP file")
        # mapped, not read: the chunks are decompressed straight from the page cache
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
            view = memoryview(mapped)
            walk = _Walk(path, verify_chunks=verify)
            error = None
            try:
                end = finish(view, path) if verify else None
                checked = end is not None and end.data_crc != 0
                walk.verify_chunks = verify and not checked
                complete, why = walk.run(view, end if checked else None)
            except Exception as exc:
                # the failing frames hold slices of the map, which could then not be closed
                traceback.clear_frames(exc.__traceback__)
                if isinstance(exc, LogFormatError):
                    error = exc
                elif isinstance(exc, _DAMAGE):
                    error = walk.fail(f"damaged log ({type(exc).__name__}: {exc})")
                else:  # a bug of ours, not damage: raised as it is, below
                    error = exc
            finally:
                view.release()
    if error is not None:
        raise error

    steps, step_times = _gather_steps(walk)
    if any(len(p) != cdr.TRIAL_LAYOUT.size for p in walk.trial_payloads):
        raise walk.fail("a /trial message has the wrong length (another schema version?)")
    trials = cdr.decode(b"".join(walk.trial_payloads), cdr.TRIAL_LAYOUT)
    trial_times = np.asarray(walk.trial_times, dtype=np.uint64)

    record = walk.metadata[SCHEMA_RECORD]
    words = [record.get(f"word.{i}", "") for i in range(int(record.get("n_words", 0)))]
    notes = []
    if not complete:
        note = (
            f"{path}: log was never finished ({why}; a killed run?): read {len(steps)} steps "
            f"and {len(trials)} trials from {walk.chunks} complete chunks (an unfinished log "
            "has no data section CRC: its metadata is unchecked)"
        )
        notes.append(note)
        warnings.warn(note, IncompleteLogWarning, stacklevel=2)
    return LogData(
        path=path,
        steps=steps,
        step_log_time_ns=step_times,
        trials=trials,
        trial_log_time_ns=trial_times,
        metadata=walk.metadata,
        urdf=walk.urdf or "",
        words=words,
        complete=complete,
        chunks=walk.chunks,
        notes=notes,
    )
