"""Log rows as Arrow tables, the hand-off to polars (``pl.from_arrow`` takes them without a copy).

Array fields become fixed-size-list columns over one contiguous float buffer, so a 1M-step table
is built with one copy per field and no per-row objects; each field's comment from the schema
travels as Arrow field metadata.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from grounding.logging import schema
from grounding.logging.reader import LogData

_COMMENTS = {
    schema.STEP_DTYPE: {f.name: f.comment for f in schema.STEP_FIELDS},
    schema.TRIAL_DTYPE: {f.name: f.comment for f in schema.TRIAL_FIELDS},
}


def _column(values: np.ndarray) -> pa.Array:
    flat = pa.array(np.ascontiguousarray(values).reshape(-1))
    if values.ndim == 1:
        return flat
    return pa.FixedSizeListArray.from_arrays(flat, values.shape[1])


def to_arrow(rows: np.ndarray, log_time_ns: np.ndarray | None = None) -> pa.Table:
    """STEP_DTYPE or TRIAL_DTYPE rows → a Table, with a leading ``log_time_ns`` column if given."""
    comments = _COMMENTS.get(rows.dtype, {})
    fields, arrays = [], []
    if log_time_ns is not None:
        if len(log_time_ns) != len(rows):
            raise ValueError("one log time per row")
        arrays.append(pa.array(np.asarray(log_time_ns).astype(np.int64)))
        fields.append(
            pa.field(
                "log_time_ns",
                pa.int64(),
                nullable=False,
                metadata={"comment": "sim time of the message, ns"},
            )
        )
    for name in rows.dtype.names:
        arr = _column(rows[name])
        meta = {"comment": comments[name]} if name in comments else None
        fields.append(pa.field(name, arr.type, nullable=False, metadata=meta))
        arrays.append(arr)
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def steps_arrow(log: LogData) -> pa.Table:
    return to_arrow(log.steps, log.step_log_time_ns)


def trials_arrow(log: LogData) -> pa.Table:
    return to_arrow(log.trials, log.trial_log_time_ns)
