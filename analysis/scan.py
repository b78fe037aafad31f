"""Lazy polars frames over a run's logs: ``scan_run`` (every /step row of every replication)
and ``scan_trials`` (every /trial row), through polars' IO-plugin interface.

``frames.steps`` decodes whole logs: a 10-replication paper run holds ~9 M steps and ~3 GB of
fields, and a question about the hidden units at test needs a few MB of them.  Here polars
hands the source the columns, the predicate and the row limit of the query, and the source
reads only that:

- projection: only the fields the query names (or its predicate, or a derived column, needs)
  are copied out of the decompressed chunks (``logging.selective.batches``);
- predicate: the conjuncts that refer only to ``replication``, ``stage``, ``stage_name``,
  ``epoch`` and ``global_epoch`` are evaluated on every (stage, epoch) a log can hold, for
  that log's replication.  A log with none of them wanted is not opened; in a training log,
  whose keys never decrease, ``logging.selective.LogScan.plan`` bisects the chunks by probing their
  first rows and reads only those that can hold a wanted key.  The whole predicate is then
  applied exactly to the rows decoded, so the pushdown only ever saves work.  A word (or any
  other column) filters rows but skips no chunk: every ~29-trial chunk of training holds most
  words, and which it holds is written only inside the chunk;
- ``n_rows`` stops reading once that many rows are decoded; batches are at most
  ``batch_size`` rows.

Without a row limit the logs are decoded two at a time, in threads (the work is zstd, numba
kernels and polars, which release the GIL), and handed to polars in replication order: a full
scan of a paper run keeps both cores busy instead of one.

Columns: ``replication`` (Int16), ``log_time_ns`` (Int64, sim time), every logged field under
its schema name and type (``hidden`` is an ``Array(Float32, 8)``, codes stay integers), then
``stage_name`` and ``phase_name`` (Enums of the stage and phase names), ``word_name`` (an Enum
of the log's words in input-unit order), ``level`` (Int8: 0 basic, 1 HG1, 2 HG2) and
``global_epoch`` (Int32: epochs counted across the stages), as in ``frames``; on /step,
``joint_error`` (demonstrator − imitator, analysis/columns.py).  A filter comparing an Enum
column with a name it cannot hold raises (``columns.check_enum_filters``).
"""

from __future__ import annotations

import os
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl
from polars.io.plugins import register_io_source

from grounding.core.names import PHASES, STAGES
from grounding.logging import selective
from grounding.logging.chunks import LogChunks, ScanStats
from grounding.logging.errors import IncompleteLogWarning
from grounding.logging.selective import INF, KEY_BITS, KeyFilter, LogScan, Stream

from .columns import JOINT_ERROR, JOINT_ERROR_FIELDS, check_enum_filters, joint_error
from .frames import context_columns, lookup
from .meta import RunMeta
from .source import LogRef, Run, open_run

__all__ = ["ScanStats", "scan_run", "scan_trials"]

KEY_COLUMNS = frozenset({"replication", "stage", "stage_name", "epoch", "global_epoch"})
# derived column -> the logged fields it is computed from
DERIVED = {"replication": (), "stage_name": ("stage",), "phase_name": ("phase",),
           "word_name": ("word",), "level": ("word",), "global_epoch": ("stage", "epoch"),
           JOINT_ERROR: JOINT_ERROR_FIELDS}
LOGS_AHEAD = min(2, os.cpu_count() or 1)  # logs decoded at once by a full scan
_POLARS = {"u1": pl.UInt8, "u2": pl.UInt16, "u4": pl.UInt32, "f4": pl.Float32,
           "f8": pl.Float64}


def _dtype(stream: Stream, name: str) -> pl.DataType:
    field = next(f for f in stream.layout.fields if f.name == name)
    scalar = _POLARS[field.numpy_type.str.lstrip("<>|=")]
    return pl.Array(scalar, field.count) if field.count > 1 else scalar


def _derived(meta: RunMeta, replication: int) -> dict[str, pl.Expr]:
    exprs = {e.meta.output_name(): e for e in context_columns(meta, replication)}
    exprs["stage_name"] = lookup("stage", dict(enumerate(STAGES)), pl.Enum(STAGES)
                                 ).alias("stage_name")
    exprs["phase_name"] = lookup("phase", dict(enumerate(PHASES)), pl.Enum(PHASES)
                                 ).alias("phase_name")
    return exprs


def conjuncts(predicate: pl.Expr) -> list[pl.Expr]:
    """The terms of a predicate's top-level ``&`` chain (the predicate itself if it is none)."""
    parts = predicate.meta.pop()
    if len(parts) == 2 and (parts[1] & parts[0]).meta.eq(predicate):
        return conjuncts(parts[1]) + conjuncts(parts[0])
    return [predicate]


def _keyed(predicate: pl.Expr | None) -> pl.Expr | None:
    """The part of a predicate that a row's replication, stage and epoch alone decide."""
    if predicate is None:
        return None
    terms = [t for t in conjuncts(predicate) if set(t.meta.root_names()) <= KEY_COLUMNS]
    return pl.all_horizontal(terms) if terms else None


def key_filter(expr: pl.Expr, meta: RunMeta, replication: int) -> KeyFilter:
    """``expr`` evaluated once on every key (stage << 16 | epoch) of the run's stages: which
    key ranges hold a wanted key, and which hold only wanted ones."""
    key = np.arange(len(STAGES) << KEY_BITS, dtype=np.int64)
    domain = pl.DataFrame({"stage": (key >> KEY_BITS).astype(np.uint8),
                           "epoch": (key & 0xFFFF).astype(np.uint16)})
    derived = _derived(meta, replication)
    domain = domain.with_columns(derived[c] for c in ("replication", "stage_name",
                                                      "global_epoch"))
    mask = domain.select(expr.fill_null(True)).to_series().to_numpy().astype(bool)
    ones = np.concatenate([[0], np.cumsum(mask)])
    n = len(mask)

    def count(lo: int, hi: float) -> tuple[int, int]:
        top = n - 1 if hi >= n else int(hi)
        return (int(ones[top + 1] - ones[lo]), top - lo + 1) if lo <= top else (0, 0)

    def wanted(lo: int, hi: float) -> bool:
        return count(lo, hi)[0] > 0

    def every(lo: int, hi: float) -> bool:
        hit, size = count(lo, hi)
        return size > 0 and hit == size

    return KeyFilter(wanted, every)


@dataclass
class _Source:
    """The IO source polars calls: one stream of every log of a run."""

    run: Run
    stream: Stream
    stats: ScanStats
    verify_crc: bool

    @property
    def fields(self) -> list[str]:
        return list(self.stream.layout.names)

    @property
    def has_angles(self) -> bool:
        return set(JOINT_ERROR_FIELDS) <= set(self.fields)

    def schema(self) -> dict[str, pl.DataType]:
        enums = self.enums()
        return {"replication": pl.Int16, "log_time_ns": pl.Int64,
                **{name: _dtype(self.stream, name) for name in self.fields},
                **{name: pl.Enum(values) for name, values in enums.items()},
                "level": pl.Int8, "global_epoch": pl.Int32,
                **({JOINT_ERROR: _dtype(self.stream, "imitator_angles")}
                   if self.has_angles else {})}

    def enums(self) -> dict[str, list[str]]:
        return {"stage_name": list(STAGES), "phase_name": list(PHASES),
                "word_name": [w.name for w in self.run.meta.words]}

    def __call__(self, with_columns: list[str] | None, predicate: pl.Expr | None,
                 n_rows: int | None, batch_size: int | None) -> Iterator[pl.DataFrame]:
        check_enum_filters(predicate, self.enums())  # a name no row can hold: say so
        columns = list(self.schema() if with_columns is None else with_columns)
        needed = set(columns) | set(predicate.meta.root_names() if predicate is not None
                                    else ())
        fields = [f for f in self.fields if f in needed
                  or any(f in DERIVED.get(c, ()) for c in needed)]
        fields += ["log_time"] if "log_time_ns" in needed else []
        fields = fields or ["stage"]  # a frame's height needs one column, even for pl.len()
        query = _Query(columns, needed, fields, predicate, batch_size or 1 << 16)
        if n_rows is not None:
            yield from self._head(query, n_rows)
            return
        keyed = _keyed(predicate)
        jobs = []
        for ref in self.run.logs:
            filt = None if keyed is None else key_filter(keyed, self.run.meta, ref.replication)
            if filt is not None and not filt.wanted(0, INF):
                self.stats.add(files_skipped=1)
                continue
            jobs.append((ref, filt))
        # every log whole: the next ones are decoded in threads meanwhile, in order (the
        # decoding is numba, zstd and polars, which release the GIL)
        stop = threading.Event()

        def decode(job: tuple[LogRef, KeyFilter | None]) -> tuple[list[str], list]:
            notes: list[str] = []
            frames = [frame for _, frame in self._frames(*job, query, None, notes.append, stop,
                                                         read_ahead=len(jobs) < 2)]
            return notes, frames

        logs = selective.ahead(decode, jobs, LOGS_AHEAD, queued=LOGS_AHEAD)
        try:
            for notes, frames in logs:
                for note in notes:
                    _warn_unfinished(note)
                yield from frames
        finally:  # a consumer that stops early: the logs being decoded stop at their next batch
            stop.set()
            logs.close()

    def _head(self, query: _Query, n_rows: int) -> Iterator[pl.DataFrame]:
        """The frames up to ``n_rows`` rows (counted before the predicate, so that no chunk is
        skipped), log by log, reading no chunk ahead."""
        left = n_rows
        for ref in self.run.logs:
            if left <= 0:
                return
            for height, frame in self._frames(ref, None, query, left, _warn_unfinished):
                left -= height
                yield frame

    def _frames(self, ref: LogRef, filt: KeyFilter | None, query: _Query, limit: int | None,
                warn: Callable[[str], None], stop: threading.Event | None = None,
                read_ahead: bool = True) -> Iterator[tuple[int, pl.DataFrame]]:
        """One log's frames, each with its height before the predicate.  ``read_ahead``: its
        chunks are read in threads of their own (not while other logs are decoded at once,
        whose threads already keep the cores busy, nor under a row limit)."""
        derived = {**_derived(self.run.meta, ref.replication), JOINT_ERROR: joint_error()}
        for data in self._read(ref.path, filt, query.fields, query.batch_size, limit, warn,
                               read_ahead and limit is None):
            if stop is not None and stop.is_set():
                return
            frame = pl.DataFrame(data).with_columns(derived[c] for c in DERIVED
                                                    if c in query.needed)
            height = frame.height
            if query.predicate is not None:
                frame = frame.filter(query.predicate)
            yield height, frame.select(query.columns)

    def _read(self, path: Path, filt: KeyFilter | None, fields: list[str], size: int,
              limit: int | None, warn: Callable[[str], None], read_ahead: bool
              ) -> Iterator[dict[str, np.ndarray]]:
        with LogChunks(path, self.stats, verify_crc=self.verify_crc) as log:
            if not log.complete:
                warn(f"{path}: log was never finished ({log.why}; a killed run?): reading its "
                     f"{len(log.chunks)} complete chunks")
            scan = LogScan(log, self.stream)
            blocks = scan.blocks(scan.plan(filt), read_ahead=read_ahead)
            for data in selective.batches(blocks, fields, size, limit, self.stats):
                if "log_time" in data:
                    data["log_time_ns"] = data.pop("log_time").view(np.int64)
                yield data


@dataclass(frozen=True)
class _Query:
    """What one ``collect`` asks of the source: its columns, the names its columns and
    predicate need, the logged fields to copy, the predicate, rows per batch."""

    columns: list[str]
    needed: set[str]
    fields: list[str]
    predicate: pl.Expr | None
    batch_size: int


def _warn_unfinished(note: str) -> None:
    warnings.warn(note, IncompleteLogWarning, stacklevel=2)


def _scan(path: str | Path | Run, stream: Stream, stats: ScanStats | None,
          verify_crc: bool) -> pl.LazyFrame:
    run = path if isinstance(path, Run) else open_run(path)
    source = _Source(run, stream, ScanStats() if stats is None else stats, verify_crc)
    return register_io_source(source, schema=source.schema(),
                              explain_name=f"grounding {stream.topic}",
                              explain_detail=f"{len(run.logs)} logs of {run.path}")


def scan_run(path: str | Path | Run, *, stats: ScanStats | None = None,
             verify_crc: bool = False) -> pl.LazyFrame:
    """Every /step row of a run folder (every replication) or of one ``.mcap`` log, lazily.

    The path is checked now (an ``AnalysisError`` if it is not a run); logs are read when the
    frame is collected.  ``stats`` counts what the scans read; ``verify_crc`` checks each read
    chunk's CRC as ``read_log`` does.  A log that was never finished is read up to its last
    complete chunk, with an ``IncompleteLogWarning``."""
    return _scan(path, selective.STEPS, stats, verify_crc)


def scan_trials(path: str | Path | Run, *, stats: ScanStats | None = None,
                verify_crc: bool = False) -> pl.LazyFrame:
    """Every /trial row (the runner's scores of each trial: ``first_step``, ``n_steps``,
    final and average posture error) of a run folder or a log, lazily; as ``scan_run``."""
    return _scan(path, selective.TRIALS, stats, verify_crc)

