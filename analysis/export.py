"""A run's steps and trials as parquet files: ``grounding export RUN --to parquet``.

The logs stay the record; this is a copy in the format other tools read without this package:
DuckDB (``SELECT ... FROM 'RUN/parquet/steps.parquet'``), pandas (``pd.read_parquet``), R,
Spark.  The columns are ``scan_run``'s and ``scan_trials``'s (docs/ANALYSIS.md), written by
polars' streaming sink, so a paper run's ~7.5 M steps never sit in memory at once: the codes
and their Enum names, every 8-vector as a fixed-size list (DuckDB ``FLOAT[8]``), and
``joint_error``.  A selection (replications, stages, words) is a filter of the same scan.
The folder is written under a temporary name and renamed into place: whole, or not at all,
and never over an existing one.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import polars as pl

from grounding.core.files import new_folder
from grounding.core.runfolder import PARQUET, STEPS_PARQUET, TRIALS_PARQUET

from .errors import AnalysisError
from .scan import scan_run, scan_trials
from .source import Run, open_run


def default_out(run: Run) -> Path:
    """``<run>/parquet`` for a run folder, ``<folder>/<log name>-parquet`` beside a log."""
    if run.is_folder:
        return run.path / PARQUET
    return run.path.parent / f"{run.path.stem}-{PARQUET}"


def _selection(replications: Sequence[int] | None, stages: Sequence[str] | None,
               words: Sequence[str] | None) -> list[pl.Expr]:
    out = []
    if replications:
        out.append(pl.col("replication").is_in(list(replications)))
    if stages:  # one comparison each, so that a name no stage has is refused (columns.py)
        out.append(pl.any_horizontal(pl.col("stage_name") == s for s in stages))
    if words:
        out.append(pl.any_horizontal(pl.col("word_name") == w for w in words))
    return out


def export_parquet(path: str | Path | Run, out: str | Path | None = None, *,
                   replications: Sequence[int] | None = None,
                   stages: Sequence[str] | None = None,
                   words: Sequence[str] | None = None, verify_crc: bool = True) -> Path:
    """Write ``steps.parquet`` and ``trials.parquet`` of a run folder or a log into the new
    folder ``out`` (default: ``default_out``); returns it.  ``replications``, ``stages`` and
    ``words`` keep only those rows (all by default).  An AnalysisError for a run that cannot
    be read or a name it does not have; a WriteError (grounding.core.files) if ``out``
    exists or cannot be written."""
    run = path if isinstance(path, Run) else open_run(path)
    folder = Path(out) if out is not None else default_out(run)
    keep = _selection(replications, stages, words)
    with new_folder(folder, "parquet export") as tmp:
        for name, frame in ((STEPS_PARQUET, scan_run(run, verify_crc=verify_crc)),
                            (TRIALS_PARQUET, scan_trials(run, verify_crc=verify_crc))):
            if keep:
                frame = frame.filter(*keep)
            try:
                frame.sink_parquet(tmp / name, compression="zstd")
            except pl.exceptions.ComputeError as e:  # polars names no file (a full disk)
                first = (str(e).strip().splitlines() or [type(e).__name__])[0]
                raise AnalysisError(f"{folder / name}: cannot write ({first})") from None
    return folder
