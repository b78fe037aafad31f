"""Logs as polars frames: one row per step (or trial), every replication, names and levels joined.

A paper run is 10 replications of ~750k steps; all fields of all of them would be ~2.4 GB.  So
a frame holds only the columns asked for, and the studies go through ``replication_frames``,
which decodes one log at a time and lets it go before the next: each study keeps its small
per-replication aggregate, and those are concatenated.  ``steps`` and ``trials`` give the
whole run as one frame for interactive use, with the same column choice.

Added to the logged fields: ``replication``; ``global_epoch`` (epochs counted across the stages
from the config's epoch counts: BG 0-49, HG1 50-149, HG2 150-299, TEST 300 for the paper);
``word_name`` (an Enum in input-unit order) and ``level`` (0 basic, 1 HG1, 2 HG2); and on
request ``posture_rms`` and ``max_joint_error``, computed from the logged angles (RMS and
largest absolute difference over the 8 joints of demonstrator - imitator).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import polars as pl

from grounding.logging import schema
from grounding.logging.reader import LogData

from .meta import RunMeta
from .source import LogRef, Run, open_run, unfinished_note

# Always present: what identifies a step and the action it belongs to.
KEYS = ("stage", "epoch", "trial", "trial_step", "step", "phase", "word", "cycle")
DERIVED = ("posture_rms", "max_joint_error")
STEP_FIELDS = {f.name for f in schema.STEP_FIELDS}


def lookup(code: str, table: dict[int, object], dtype: pl.DataType,
           strict: bool = False) -> pl.Expr:
    """``table[code]`` for each row: null for a code the table lacks, or (``strict``) an error
    for one past its largest.  A gather from a short Series: cheaper than ``replace_strict``
    (which hashes every row), the price of a derived column on a full scan."""
    values = pl.Series([table.get(c) for c in range(max(table, default=-1) + 1)], dtype=dtype)
    index = pl.col(code) if strict else pl.when(pl.col(code) < len(values)).then(pl.col(code))
    return pl.lit(values).gather(index)


def _word_columns(meta: RunMeta) -> list[pl.Expr]:
    names = pl.Enum([w.name for w in meta.words])
    return [
        lookup("word", {w.unit: w.name for w in meta.words}, names).alias("word_name"),
        lookup("word", {w.unit: w.level for w in meta.words}, pl.Int8).alias("level"),
    ]


def context_columns(meta: RunMeta, replication: int) -> list[pl.Expr]:
    """What a frame of one replication's rows gets beside its logged fields (here and in
    ``scan``): replication, global_epoch, word_name, level."""
    return [
        pl.lit(replication, dtype=pl.Int16).alias("replication"),
        (pl.col("epoch").cast(pl.Int32) + lookup("stage", meta.offsets, pl.Int32, strict=True)
         ).alias("global_epoch"),
        *_word_columns(meta),
    ]


def _angle_errors(steps: np.ndarray) -> dict[str, np.ndarray]:
    d = steps["demonstrator_angles"] - steps["imitator_angles"]
    squares = np.einsum("ij,ij->i", d, d, dtype=np.float64)  # summed in float64
    return {"posture_rms": np.sqrt(squares / d.shape[1]),
            "max_joint_error": np.abs(d).max(axis=1)}


def step_frame(log: LogData, meta: RunMeta, replication: int,
               columns: Iterable[str] = ()) -> pl.DataFrame:
    """One replication's steps with KEYS, the context columns and ``columns`` (logged field
    names such as ``hidden``, ``output``; or DERIVED names)."""
    columns = list(dict.fromkeys(columns))
    unknown = [c for c in columns if c not in STEP_FIELDS and c not in DERIVED]
    if unknown:
        raise ValueError(f"unknown step columns {unknown}; fields are {sorted(STEP_FIELDS)} "
                         f"and derived {list(DERIVED)}")
    steps = log.steps
    data: dict[str, np.ndarray] = {k: steps[k] for k in KEYS}
    derived = _angle_errors(steps) if any(c in DERIVED for c in columns) else {}
    for c in columns:
        if c not in KEYS:
            data[c] = derived[c] if c in DERIVED else np.ascontiguousarray(steps[c])
    frame = pl.DataFrame(data)
    return frame.with_columns(context_columns(meta, replication))


def trial_frame(log: LogData, meta: RunMeta, replication: int) -> pl.DataFrame:
    """One replication's /trial rows (the runner's own scores) with the context columns."""
    data = {name: log.trials[name] for name in log.trials.dtype.names}
    return pl.DataFrame(data).with_columns(context_columns(meta, replication))


@dataclass
class ReplicationFrames:
    replication: int
    steps: pl.DataFrame
    trials: pl.DataFrame
    complete: bool  # the log file was finished (not necessarily the curriculum)
    note: str | None = None  # what the report should say about an unfinished log


def needed_fields(columns: Iterable[str]) -> list[str]:
    """The logged fields ``step_frame`` reads for ``columns``: KEYS, the logged columns, and
    both robots' angles for a DERIVED one."""
    columns = list(columns)
    angles = ["demonstrator_angles", "imitator_angles"] if set(columns) & set(DERIVED) else []
    return list(dict.fromkeys([*KEYS, *(c for c in columns if c not in DERIVED), *angles]))


def load(run: Run, ref: LogRef, columns: Iterable[str] = ()) -> ReplicationFrames:
    """One replication's frames; only the fields they need are decoded, and the log is
    released before this returns."""
    columns = list(columns)
    log = run.read(ref, needed_fields(c for c in columns if c in STEP_FIELDS or c in DERIVED))
    return ReplicationFrames(ref.replication, step_frame(log, run.meta, ref.replication, columns),
                             trial_frame(log, run.meta, ref.replication), log.complete,
                             unfinished_note(log))


def replication_frames(run: Run, columns: Iterable[str] = ()) -> Iterator[ReplicationFrames]:
    """Each replication's frames in turn; only one log is decoded in memory at a time."""
    columns = tuple(columns)
    for ref in run.logs:
        yield load(run, ref, columns)


def _run(source: Run | str | Path) -> Run:
    return source if isinstance(source, Run) else open_run(source)


def steps(source: Run | str | Path, columns: Iterable[str] = ()) -> pl.DataFrame:
    """Every replication's steps as one frame (KEYS + context + ``columns``)."""
    return pl.concat([f.steps for f in replication_frames(_run(source), columns)])


def trials(source: Run | str | Path) -> pl.DataFrame:
    """Every replication's /trial rows as one frame."""
    return pl.concat([f.trials for f in replication_frames(_run(source))])
