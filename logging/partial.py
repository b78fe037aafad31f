"""A log read in part: its head, its robot, every /trial row, and the /step rows of some stages
and epochs alone, the chunks they lie in found from the summary (logging/chunks.py) and the
bisection by stage and epoch (logging/selective.py).

An episode view (``grounding replay``, ``grounding export``) shows a hundred steps of a log of
a million; reading it whole would cost seconds.  The trials say what the log holds (its
stages, each stage's epochs, each trial's word and steps), so the choice of an episode is made
on them, and only the step chunks that can hold its keys are read.  Where a read in part could
not give what a whole read gives (an unfinished log, whose last steps may have no trial row; a
log without its summary), ``read_keys`` says so (None) and the caller reads the log whole.

What is read is checked as a whole read checks it: with ``verify``, the data section's CRC
(every byte before the Data End, a pass of ``zlib.crc32`` over the file, nothing decompressed)
and the summary's, and each chunk read against its own; without, nothing but the chunks the
episode needs and the trial chunks is read at all.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grounding.logging import cdr
from grounding.logging.chunk_rows import packed
from grounding.logging.chunks import LogChunks, ScanStats
from grounding.logging.log_names import SCHEMA_RECORD, STEP_TOPIC, schema_words
from grounding.logging.reader import LogData, check_order
from grounding.logging.selective import KEY_BITS, TRIALS, KeyFilter, LogScan, Stream, keys


@dataclass(frozen=True)
class KeyRanges:
    """Keys (``stage << 16 | epoch``) in any of the inclusive ``ranges``: a stage's, an
    epoch's."""

    ranges: tuple[tuple[int, int], ...]

    @classmethod
    def of(cls, stage: int, epoch: int | None = None) -> KeyRanges:
        first = stage << KEY_BITS
        return cls(((first, first | 0xFFFF),) if epoch is None else ((first | epoch,) * 2,))

    def filter(self) -> KeyFilter:
        return KeyFilter(lambda lo, hi: any(a <= hi and lo <= b for a, b in self.ranges),
                         lambda lo, hi: any(a <= lo and hi <= b for a, b in self.ranges))

    def mask(self, k: np.ndarray) -> np.ndarray:
        out = np.zeros(len(k), bool)
        for a, b in self.ranges:
            out |= (k >= a) & (k <= b)
        return out


@dataclass
class Opened:
    """A log open for reading in part (its head and summary read) and its /trial rows."""

    log: LogChunks
    trials: np.ndarray
    trial_times: np.ndarray


def read_trials(path: str | os.PathLike, *, verify: bool = True,
                stats: ScanStats | None = None) -> Opened | None:
    """The log open and its /trial rows, or None where a read in part would not be a whole
    read's (an unfinished log: see the module's text).  The caller closes ``Opened.log``."""
    log = LogChunks(path, stats or ScanStats(), verify_crc=verify)
    if not log.complete:
        log.close()
        return None
    if verify:  # every byte's CRC, as a whole read checks it; nothing decompressed
        try:
            log.check_crcs()
        except BaseException:
            log.close()
            raise
    try:
        scan = LogScan(log, TRIALS)
        trials, times = packed(list(scan.blocks(scan.plan(None))), cdr.TRIAL_LAYOUT)
    except BaseException:
        log.close()
        raise
    return Opened(log, trials, times)


def read_keys(opened: Opened, wanted: KeyRanges) -> LogData:
    """The open log with only the /step rows whose keys ``wanted`` holds."""
    log, walker = opened.log, opened.log.walk
    scan = LogScan(log, Stream(STEP_TOPIC, walker.step_layout, "step"))
    blocks = [block[wanted.mask(keys(block))] for block in
              scan.blocks(scan.plan(wanted.filter()))]
    steps, times = packed(blocks, walker.step_layout)
    check_order(log.path, steps["step"], STEP_TOPIC, "step")
    for ref in [ref for ref in log.chunks if ref.holds(walker.robot_channel)][:1]:
        walker.rows_of(log.read(ref))  # the URDF: in the writer's first chunk
    try:
        words = schema_words(log.metadata[SCHEMA_RECORD])
    except ValueError as e:
        raise walker.fail(f"its {SCHEMA_RECORD!r} metadata {e}") from None
    return LogData(path=Path(log.path), steps=steps, step_log_time_ns=times,
                   trials=opened.trials, trial_log_time_ns=opened.trial_times,
                   metadata=log.metadata, urdf=walker.urdf or "", words=words, complete=True,
                   chunks=log.stats.chunks_read)
