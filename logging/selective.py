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
wants, knowing nothing of chunks.  Only the chunks of the stream's own channel are planned: in
our writer's files /step and /trial have chunks of their own, so a scan of /trial reads the
trial chunks alone.  ``blocks`` yields each read chunk's rows (a structured view of the
decompressed bytes: logging/chunk_rows.py), ``batches`` copies out only the fields asked for:
projection costs one copy of the fields a query names, never a decode of the whole row.  The
chunks are read and decompressed in threads ahead of the caller (zstd lets go of the GIL).
"""

from __future__ import annotations

import itertools
import math
import os
import struct
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from grounding.logging import cdr, chunk_rows
from grounding.logging.chunks import ChunkRef, LogChunks
from grounding.logging.errors import LogFormatError
from grounding.logging.log_names import STEP_TOPIC, TRIAL_TOPIC
from grounding.logging.mcap_layout import MESSAGE_HEADER
from grounding.logging.reader import check_order

KEY_BITS = 16  # epoch is a uint16
INF = math.inf  # the upper bound of the last chunk's keys: unknown without reading it

READ_AHEAD = min(2, os.cpu_count() or 1)  # threads reading chunks ahead of the decoding
QUEUED = 16  # chunks read ahead at most (~9 MB): slack while the caller builds a batch
_POOLS = itertools.count()  # names the read-ahead pools' threads
# ``wanted(lo, hi)`` says whether a key in [lo, hi] is wanted, ``every(lo, hi)`` whether all are
Wanted = Callable[[int, float], bool]


@dataclass(frozen=True)
class KeyFilter:
    wanted: Wanted
    every: Wanted


@dataclass(frozen=True)
class Stream:
    """A channel of the writer's, the layout of its messages, and its field whose numbers
    only go up through a file (checked in every chunk read: reader.check_order)."""

    topic: str
    layout: cdr.CdrLayout
    counter: str


STEPS = Stream(STEP_TOPIC, cdr.STEP_LAYOUT, "step")
TRIALS = Stream(TRIAL_TOPIC, cdr.TRIAL_LAYOUT, "first_step")


@dataclass(frozen=True)
class Planned:
    """A chunk to read, and the keys its rows must lie between (when the log was bisected)."""

    ref: ChunkRef
    lo: float = 0
    hi: float = INF


def keys(rows) -> np.ndarray:
    """The keys of rows (anything with ``stage`` and ``epoch`` columns)."""
    return (rows["stage"].astype(np.int64) << KEY_BITS) | rows["epoch"]


class _Unordered(Exception):
    """A probe found a chunk out of curriculum order: the file is read whole instead."""


class LogScan:
    """One stream of one open log: its chunks, a plan over them, and their rows."""

    def __init__(self, log: LogChunks, stream: Stream):
        self.log = log
        if stream.topic == STEP_TOPIC:  # the log's own /step layout (its network's)
            stream = Stream(STEP_TOPIC, log.walk.step_layout, stream.counter)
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

    def blocks(self, plan: list[Planned], read_ahead: bool = True) -> Iterator[np.ndarray]:
        """Each planned chunk's rows of this stream, found in the decompressed chunk.
        ``read_ahead``: the next chunks are read and walked in threads meanwhile (not for a
        reader that may stop early: it would read chunks it never uses)."""
        walker = self.log.walk
        layouts = walker.layouts()

        def read(planned: Planned) -> tuple:
            data = self.log.read(planned.ref)
            return planned, data, chunk_rows.strided(data, layouts)

        chunks = ahead(read, plan, READ_AHEAD if read_ahead else 0)
        last = -1
        for planned, data, found in chunks:
            walker.step_rows, walker.trial_rows = [], []
            try:
                walker.rows_of(data, found)
            except (ValueError, IndexError, struct.error) as e:
                raise LogFormatError(f"{self.log.path}: damaged chunk at offset "
                                     f"{planned.ref.offset} ({e})") from None
            mine = walker.step_rows if self.stream.topic == STEP_TOPIC else walker.trial_rows
            for block in mine:
                if not len(block):
                    continue
                if planned.lo > 0 or planned.hi < INF:
                    self._check_order(block, planned)
                last = check_order(self.log.path, block[self.stream.counter],
                                   self.stream.topic, self.stream.counter, last)
                yield block

    def _check_order(self, block: np.ndarray, planned: Planned) -> None:
        k = keys(block)
        if len(k) and (k.min() < planned.lo or k.max() > planned.hi or (np.diff(k) < 0).any()):
            raise LogFormatError(f"{self.log.path}: its {self.stream.topic} rows are not in "
                                 "curriculum order, so chunks cannot be skipped by stage or "
                                 "epoch; filter after collecting instead")


def ahead(read: Callable, items: list, workers: int, queued: int = QUEUED) -> Iterator:
    """``map(read, items)``, with up to ``queued`` next reads running in ``workers`` threads
    meanwhile (reading and decompressing a chunk, walking and copying it release the GIL)."""
    if len(items) < 2 or workers < 1:
        yield from map(read, items)
        return
    name = f"read-ahead-{next(_POOLS)}"
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix=name)
    try:
        pending: deque = deque()
        for item in items:
            pending.append(pool.submit(read, item))
            if len(pending) > queued:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        # a consumer that stops early leaves the reads not yet started unread, and waits for
        # those under way; unless this runs in one of the pool's own threads (a generator is
        # closed where its last reference goes: polars may drop it in any thread)
        inside = threading.current_thread().name.startswith(name + "_")
        pool.shutdown(wait=not inside, cancel_futures=True)


def batches(blocks: Iterable[np.ndarray], fields: list[str], size: int,
            limit: int | None = None, stats=None) -> Iterator[dict[str, np.ndarray]]:
    """The named fields (and ``log_time``) of the rows of ``blocks`` (chunk_rows.record_dtype
    rows) as contiguous arrays of their wire types, in batches of at most ``size`` rows and
    ``limit`` rows in all.  Each block is copied into its batch's arrays as it comes (one copy
    a field), so that the decompressed chunk it lies in is let go before the next is read."""
    left = math.inf if limit is None else limit
    out: dict[str, np.ndarray] | None = None
    rows = room = 0
    for block in blocks:
        while len(block) and left > 0:
            if out is None:
                room, rows = int(min(size, left)), 0
                out = {name: np.empty((room, *block.dtype[name].shape),
                                      block.dtype[name].base) for name in fields}
            head, block = block[:room - rows], block[room - rows:]
            for name, column in out.items():
                column[rows:rows + len(head)] = head[name]
            rows += len(head)
            left -= len(head)
            if rows == room or left <= 0:
                yield _batch(out, rows, fields, stats)
                out = None
        if left <= 0:
            return
    if out is not None:
        yield _batch(out, rows, fields, stats)


def _batch(out: dict[str, np.ndarray], rows: int, fields: list[str],
           stats) -> dict[str, np.ndarray]:
    if stats is not None:
        stats.fields.update(fields)
        stats.add(rows=rows)
    return {name: a[:rows] for name, a in out.items()}
