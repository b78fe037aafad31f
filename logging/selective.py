"""One log read selectively: which chunks a query needs, and their rows as numpy views.

A training log is written in curriculum order, so its (stage, epoch) never decreases from one
step to the next (BG epochs 0..49, HG1 0..99, HG2 0..149, TEST 0), and the same holds for its
/trial rows.  So every row of a chunk lies, in that order, between the first row of the chunk
and the first row of the next one, and a chunk's first row is cheap to learn (``first_record``
decompresses a chunk's first block only).  ``plan`` bisects the file's chunks with such probes
and keeps the chunks whose range of keys can hold a key the caller wants: a TEST-only query on
a paper log probes ~9 chunks and reads 1 of 319.  A log not in that order (a ``grounding talk``
session, which goes back and forth between TEST and teaching) is never bisected, and a read
chunk whose rows break the order is an error rather than a silent gap.

The key of a row is ``stage << 16 | epoch`` (epoch is a uint16); the caller says which keys it
wants, knowing nothing of chunks.  ``blocks`` yields each read chunk's rows as structured views
of the decompressed bytes, ``gather`` copies out only the fields asked for: projection costs
one copy of the fields a query names, never a decode of the whole row.
"""

from __future__ import annotations

import math
import os
import struct
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from grounding.logging import cdr
from grounding.logging.chunks import ChunkRef, LogChunks
from grounding.logging.errors import LogFormatError
from grounding.logging.mcap_layout import MESSAGE_HEADER
from grounding.logging.writer import STEP_TOPIC, TRIAL_TOPIC

KEY_BITS = 16  # epoch is a uint16
INF = math.inf  # the upper bound of the last chunk's keys: unknown without reading it

READ_AHEAD = min(2, os.cpu_count() or 1)  # threads reading chunks ahead of the decoding
# ``wanted(lo, hi)`` says whether a key in [lo, hi] is wanted, ``every(lo, hi)`` whether all are
Wanted = Callable[[int, float], bool]


@dataclass(frozen=True)
class KeyFilter:
    wanted: Wanted
    every: Wanted


@dataclass(frozen=True)
class Stream:
    """A channel of the writer's and the layout of its messages."""

    topic: str
    layout: cdr.CdrLayout


STEPS = Stream(STEP_TOPIC, cdr.STEP_LAYOUT)
TRIALS = Stream(TRIAL_TOPIC, cdr.TRIAL_LAYOUT)


@dataclass(frozen=True)
class Planned:
    """A chunk to read, and the keys its rows must lie between (when the log was bisected)."""

    ref: ChunkRef
    lo: float = 0
    hi: float = INF


@dataclass
class Block:
    """Rows of one stream from one chunk: ``rows`` a structured view with the layout's field
    names, ``log_time`` their log times in ns."""

    rows: np.ndarray
    log_time: np.ndarray

    def __len__(self) -> int:
        return len(self.rows)

    def split(self, n: int) -> tuple[Block, Block]:
        return (Block(self.rows[:n], self.log_time[:n]),
                Block(self.rows[n:], self.log_time[n:]))


def keys(rows: np.ndarray) -> np.ndarray:
    return (rows["stage"].astype(np.int64) << KEY_BITS) | rows["epoch"]


class _Unordered(Exception):
    """A probe found a chunk out of curriculum order: the file is read whole instead."""


class LogScan:
    """One stream of one open log: its chunks, a plan over them, and their rows."""

    def __init__(self, log: LogChunks, stream: Stream):
        self.log = log
        self.stream = stream
        self.channel = log.channel(stream.topic)
        self.chunks = [c for c in log.chunks if c.holds(self.channel)] if self.channel >= 0 \
            else []
        log.stats.add(chunks_total=len(self.chunks))
        self._heads: dict[int, int | None] = {}

    @property
    def ordered(self) -> bool:
        """A training log (curriculum order); a talk session's log is not."""
        return "talk" not in self.log.metadata

    def plan(self, keyed: KeyFilter | None) -> list[Planned]:
        """The chunks to read, in file order: all of them, or (an ordered log and a filter)
        those whose keys can include a wanted one."""
        if keyed is None or not self.chunks:
            return [Planned(c) for c in self.chunks]
        if not keyed.wanted(0, INF):
            return []
        if not self.ordered or keyed.every(0, INF):
            return [Planned(c) for c in self.chunks]
        out: list[Planned] = []
        try:
            self._bisect(0, len(self.chunks), 0, INF, keyed, out)
        except _Unordered:
            return [Planned(c) for c in self.chunks]
        return out

    def _bisect(self, a: int, b: int, lo: float, hi: float, keyed: KeyFilter,
                out: list[Planned]) -> None:
        if not keyed.wanted(lo, hi):
            return
        if b - a == 1 or keyed.every(lo, hi):
            out.extend(Planned(c, lo, hi) for c in self.chunks[a:b])
            return
        m = (a + b) // 2
        k = self._head(m)
        if k is None or not lo <= k <= hi:
            raise _Unordered
        self._bisect(a, m, lo, k, keyed, out)
        self._bisect(m, b, k, hi, keyed, out)

    def _head(self, i: int) -> int | None:
        """The key of chunk i's first row (a probe, remembered)."""
        if i not in self._heads:
            record = self.log.first_record(self.chunks[i], self.channel)
            self._heads[i] = None if record is None else int(
                keys(cdr.wire_view(record[MESSAGE_HEADER:], self.stream.layout))[0])
        return self._heads[i]

    def blocks(self, plan: list[Planned], read_ahead: bool = True) -> Iterator[Block]:
        """Each planned chunk's rows of this stream, as views of the decompressed chunk.
        ``read_ahead``: the next chunks are read in threads meanwhile (not for a reader that
        may stop early: it would read chunks it never uses)."""
        walk = self.log.walk
        chunks = _ahead(lambda planned: (planned, self.log.read(planned.ref)), plan,
                        READ_AHEAD if read_ahead else 0)
        for planned, data in chunks:
            walk.step_blocks, walk.trial_payloads, walk.trial_times = [], [], []
            try:
                walk.chunk_records(data)
            except (ValueError, IndexError, struct.error) as e:
                raise LogFormatError(f"{self.log.path}: damaged chunk at offset "
                                     f"{planned.ref.offset} ({e})") from None
            for block in self._chunk_blocks(walk):
                if planned.lo > 0 or planned.hi < INF:
                    self._check_order(block, planned)
                yield block

    def _chunk_blocks(self, walk) -> list[Block]:
        if self.stream is TRIALS:
            if not walk.trial_payloads:
                return []
            if any(len(p) != cdr.TRIAL_LAYOUT.size for p in walk.trial_payloads):
                raise walk.fail("a /trial message has the wrong length (another schema version?)")
            rows = cdr.wire_view(b"".join(walk.trial_payloads), cdr.TRIAL_LAYOUT)
            return [Block(rows, np.asarray(walk.trial_times, dtype=np.uint64))]
        header = np.frombuffer(cdr.ENCAPSULATION, np.uint8)
        out = []
        for view in walk.step_blocks:
            if not (view["_cdr_encapsulation"] == header).all():
                raise walk.fail("a /step payload lacks the CDR little-endian header 00 01 00 00")
            out.append(Block(view, view["log_time"]))
        return out

    def _check_order(self, block: Block, planned: Planned) -> None:
        k = keys(block.rows)
        if len(k) and (k[0] < planned.lo or k[-1] > planned.hi or (np.diff(k) < 0).any()):
            raise LogFormatError(f"{self.log.path}: its {self.stream.topic} rows are not in "
                                 "curriculum order, so chunks cannot be skipped by stage or "
                                 "epoch; filter after collecting instead")


def _ahead(read: Callable, items: list, workers: int) -> Iterator:
    """``map(read, items)``, with the next few reads running in threads meanwhile (reading and
    decompressing a chunk releases the GIL; decoding its records does not)."""
    if len(items) < 2 or workers < 1:
        yield from map(read, items)
        return
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        pending: deque = deque()
        for item in items:
            pending.append(pool.submit(read, item))
            if len(pending) > 2 * workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:  # a consumer that stops early leaves the reads not yet started unread
        pool.shutdown(wait=True, cancel_futures=True)


def gather(blocks: list[Block], fields: list[str], stats=None) -> dict[str, np.ndarray]:
    """The named fields (and ``log_time``) of ``blocks`` as contiguous arrays: one copy each,
    of the field's bytes as an opaque block."""
    out: dict[str, np.ndarray] = {}
    layout = blocks[0].rows.dtype
    for name in fields:
        if name == "log_time":
            out[name] = np.concatenate([b.log_time for b in blocks])
            continue
        dtype, offset = layout.fields[name][:2]
        raw = np.concatenate([cdr.field_bytes(b.rows, offset, dtype.itemsize) for b in blocks])
        out[name] = raw.view(dtype.base).reshape(len(raw), *dtype.shape)
    if stats is not None:
        stats.fields.update(fields)
        stats.add(rows=sum(len(b) for b in blocks))
    return out
