"""What the columns of a scan mean beyond their logged bytes: the joints an 8-vector's entries
are, the joint error, and the names an Enum column can hold.

- ``joint_names(run)``: the 8 driven joints, in the order of every 8-vector column
  (``demonstrator_angles``, ``imitator_angles``, ``output``, ``target``, ``error``,
  ``joint_error``), read from the log's own output map; ``by_joint`` spreads such a column into
  one named column per joint.
- ``joint_error``: demonstrator − imitator per joint, the vector whose RMS is
  ``posture_error``, and NaN where ``posture_error`` is (a recall step, where nothing moves).
  Not to be confused with the logged ``error``, which is the network's teaching error,
  target − output, and NaN wherever there is no target (recall and test steps).
- ``check_enum_filters``: a filter that compares an Enum column (``stage_name``,
  ``phase_name``, ``word_name``) with a name it cannot hold would select nothing, silently;
  it raises instead, naming the names there are.
"""

from __future__ import annotations

import difflib
from pathlib import Path

import polars as pl

from .errors import AnalysisError
from .source import Run, open_run

JOINT_ERROR = "joint_error"
# derived column -> the logged fields it is computed from
JOINT_ERROR_FIELDS = ("demonstrator_angles", "imitator_angles", "posture_error")


def joint_error() -> pl.Expr:
    """demonstrator − imitator angles per joint (rad), NaN on the steps whose posture error is
    NaN (the recall steps)."""
    moved = pl.when(pl.col("posture_error").is_nan()).then(pl.lit(float("nan"), pl.Float32)) \
        .otherwise(pl.lit(1.0, pl.Float32))
    return ((pl.col("demonstrator_angles") - pl.col("imitator_angles")) * moved).alias(
        JOINT_ERROR)


def joint_names(run: Run | str | Path) -> tuple[str, ...]:
    """The names of the 8 driven joints, in the order of the entries of every 8-vector column
    (the log's ``body`` record: ``left_shoulder_upper_arm``, ..., ``right_wheels``)."""
    run = run if isinstance(run, Run) else open_run(run)
    return run.meta.outputs.names


def by_joint(column: str, run: Run | str | Path) -> list[pl.Expr]:
    """``column`` (an 8-vector) as one Float32 column per joint, named ``<column>.<joint>``:
    ``frame.select(*by_joint("joint_error", run))``."""
    return [pl.col(column).arr.get(i).alias(f"{column}.{name}")
            for i, name in enumerate(joint_names(run))]


def _literal_strings(expr: pl.Expr) -> list[str]:
    try:
        values = pl.select(expr).to_series()
    except Exception:  # not a literal polars can evaluate alone
        return []
    if values.dtype == pl.String:
        return [v for v in values.to_list() if v is not None]
    if isinstance(values.dtype, pl.List) and values.dtype.inner == pl.String:
        return [v for vs in values.to_list() for v in (vs or []) if v is not None]
    return []


def check_enum_filters(predicate: pl.Expr | None, enums: dict[str, list[str]]) -> None:
    """Raise an AnalysisError for a comparison of an Enum column of ``enums`` (name -> its
    values) with a name outside it, wherever it sits in ``predicate``.  (A name polars has
    already dropped, as ``is_in`` drops the names its Enum lacks before the predicate reaches
    the scan, cannot be seen here.)"""
    if predicate is None:
        return
    todo = [predicate]
    while todo:
        node = todo.pop()
        children = node.meta.pop()
        todo.extend(children)
        if len(children) != 2:
            continue
        columns = [c for c in children if c.meta.is_column()]
        literals = [c for c in children if c.meta.is_literal()]
        if len(columns) != 1 or len(literals) != 1:
            continue
        name = columns[0].meta.output_name()
        if name not in enums:
            continue
        for value in _literal_strings(literals[0]):
            if value not in enums[name]:
                raise AnalysisError(_unknown(name, value, enums[name]))


def _unknown(column: str, value: str, values: list[str]) -> str:
    near = difflib.get_close_matches(value, values, n=3)
    hint = f" (nearest: {', '.join(near)})" if near else ""
    return (f"{column} holds no {value!r}{hint}, so a filter comparing with it selects all "
            f"rows or none; its values are {', '.join(values)}")
