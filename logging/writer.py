"""The MCAP step sink: what the experiment runner writes one replication's log through.

It owns the log's contract (docs/ARCHITECTURE.md, "The log"): the three channels, the metadata
records a reader needs to interpret codes without the project's source (``schema``: version,
the network's hidden units a step holds, word, stage and phase names), the log level, and the
rule that log time never goes backwards.  Bytes
and chunks are ``container``'s job, field layout is ``cdr``'s.

Nothing here reads a clock or the environment, so identical calls give an identical file.
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from grounding.core.names import LOG_LEVELS
from grounding.logging import cdr, message_records, schema
from grounding.logging.container import McapContainer
from grounding.logging.errors import LogWriteError
from grounding.logging.log_names import (
    ROBOT_TOPIC,
    SCHEMA_RECORD,
    STEP_TOPIC,
    STRING_SCHEMA,
    TRIAL_TOPIC,
)
from grounding.logging.mcap_layout import MESSAGE_HEADER
from grounding.logging.message_records import Part
from grounding.logging.sink import NullSink, StepSink

# Uncompressed bytes per chunk (of one channel: /step and /trial have chunks of their own, and
# when one is full both are closed).  A killed run loses the chunks being filled and, while
# full ones are compressed and written on the container's background thread, the ones before
# them: at most 1 MiB of steps, a fraction of a second of a run.  Trials are rare, so a smaller
# chunk keeps the loss of a trials-only log to a few hundred trials.
DEFAULT_CHUNK_SIZE = {"steps": 1 << 19, "trials": 1 << 14}
_INT64_MAX = 2**63 - 1
_UINT64 = np.dtype(np.uint64)
_NO_TRIALS = schema.empty_trials(0)
_NO_TIMES = np.zeros(0, np.uint64)


def _package_version() -> str:
    try:
        return version("grounding-transfer")
    except PackageNotFoundError:
        return "0+unknown"


def schema_metadata(words: list[str], hidden_units: int = schema.N_HIDDEN) -> dict[str, str]:
    """The ``schema`` metadata record: everything needed to read the codes in /step and /trial."""
    record = {
        "version": str(schema.SCHEMA_VERSION),
        "step_schema": schema.SCHEMA_NAME,
        "trial_schema": schema.TRIAL_SCHEMA_NAME,
        "hidden_units": str(hidden_units),
        "step_cdr_size": str(cdr.step_layout(hidden_units).size),
        "trial_cdr_size": str(cdr.TRIAL_LAYOUT.size),
        "n_words": str(len(words)),
    }
    record.update({f"word.{i}": w for i, w in enumerate(words)})
    record.update({f"stage.{i}": s for i, s in enumerate(schema.STAGES)})
    record.update({f"phase.{i}": p for i, p in enumerate(schema.PHASES)})
    return record


def _check_metadata(metadata: Mapping[str, Mapping[str, str]]) -> None:
    for name, record in metadata.items():
        if name == SCHEMA_RECORD:
            raise ValueError(f"metadata record name {SCHEMA_RECORD!r} is reserved for the writer")
        if not isinstance(name, str) or not isinstance(record, Mapping):
            raise TypeError(f"metadata must be dict[str, dict[str, str]]; bad record {name!r}")
        for key, value in record.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise TypeError(
                    f"metadata record {name!r}: key {key!r} and value {value!r} must both be str"
                )


class McapLogWriter:
    """A StepSink writing one MCAP file.  Use as a context manager, or call ``close()``.

    ``level="steps"`` logs every step; ``"trials"`` only /trial (and the URDF and metadata).
    ``"off"`` is not a file at all: ``open_sink`` gives a NullSink for it.  ``hidden_units``:
    the network's, which a step record holds (schema.step_fields).
    Log times are sim time in ns and must never decrease (equal times are fine: a recall cycle
    that does not step the physics).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        urdf: str,
        words: list[str],
        metadata: Mapping[str, Mapping[str, str]],
        level: str = "steps",
        chunk_size: int | None = None,
        compression: str = "zstd",
        compression_level: int | None = None,
        hidden_units: int = schema.N_HIDDEN,
    ):
        if level not in ("steps", "trials"):
            raise ValueError(f"McapLogWriter level must be 'steps' or 'trials', not {level!r}")
        if len(words) > 256:
            raise ValueError("word codes are uint8: at most 256 words")
        _check_metadata(metadata)
        self.level = level
        self._log_steps = level == "steps"
        self.hidden_units = hidden_units
        self.step_layout = cdr.step_layout(hidden_units)
        self._gather = {layout.name: cdr.gather(layout)
                        for layout in (self.step_layout, cdr.TRIAL_LAYOUT)}
        self._no_steps = schema.empty_steps(0, hidden_units)
        self._last_time = 0
        self._file = McapContainer(
            path,
            library=f"grounding-transfer {_package_version()}",
            chunk_size=DEFAULT_CHUNK_SIZE[level] if chunk_size is None else chunk_size,
            compression=compression,
            compression_level=compression_level,
        )
        # finishes the file at interpreter exit or garbage collection if nobody closed it
        self._finalizer = weakref.finalize(self, _finish, self._file, os.getpid())
        try:
            self._open(urdf, list(words), metadata)
        except BaseException:
            self._finalizer.detach()
            self._file.abandon()
            raise

    def _open(self, urdf: str, words: list[str], metadata: Mapping) -> None:
        f = self._file
        step_schema = f.add_schema(
            schema.SCHEMA_NAME, "ros2msg", schema.ros2msg_text(self.step_layout.fields).encode()
        )
        trial_schema = f.add_schema(
            schema.TRIAL_SCHEMA_NAME, "ros2msg", schema.ros2msg_text(schema.TRIAL_FIELDS).encode()
        )
        string_schema = f.add_schema(STRING_SCHEMA, "ros2msg", b"string data\n")
        self._step_channel = f.add_channel(STEP_TOPIC, step_schema, "cdr")
        self._trial_channel = f.add_channel(TRIAL_TOPIC, trial_schema, "cdr")
        robot_channel = f.add_channel(ROBOT_TOPIC, string_schema, "cdr")
        f.add_metadata(SCHEMA_RECORD, schema_metadata(words, self.hidden_units))
        for name in sorted(metadata):
            f.add_metadata(name, dict(metadata[name]))
        urdf_payload = np.frombuffer(cdr.encode_string(urdf), dtype=np.uint8)[None, :]
        f.add_messages(robot_channel, urdf_payload, np.zeros(1, np.uint64))
        f.flush_chunk()  # the robot is in the file before the first step

    # -- StepSink ---------------------------------------------------------------------------

    @property
    def batch(self) -> tuple[int, int, int]:
        """BatchSink's: each message's record bytes (none for a step at level "trials"), and
        the chunk's size, which the batch then fills as the open chunk would have."""
        step = MESSAGE_HEADER + self.step_layout.size if self._log_steps else 0
        return step, MESSAGE_HEADER + cdr.TRIAL_LAYOUT.size, self._file.chunk_size

    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        self.write_batch(steps, log_time_ns, _NO_TRIALS, _NO_TIMES)

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        row = np.asarray(trial)  # one conversion, then attributes (cheaper than np.ndim's)
        if row.ndim > 1 or row.size != 1:
            raise ValueError(f"write_trial takes one TRIAL_DTYPE row, not {row.shape}")
        self.write_batch(self._no_steps, _NO_TIMES, row.reshape(1), np.asarray([log_time_ns]))

    def write_batch(self, steps: np.ndarray, step_times: np.ndarray, trials: np.ndarray,
                    trial_times: np.ndarray) -> None:
        """Blocks of steps and trials in one call, written in log-time order (a trial after
        the steps logged at or before its time): the file a write_steps and a write_trial
        call per action would give, at one call's cost."""
        if self._file.closed:
            raise LogWriteError(f"log {self._file.path} is closed")
        st = self._times(step_times, len(steps))
        tt = self._times(trial_times, len(trials))
        self._last_time = max(self._last_time, int(st[-1]) if len(st) else 0,
                              int(tt[-1]) if len(tt) else 0)
        parts = []
        if self._log_steps and len(st):
            parts.append(self._part(self._step_channel, steps, st, self.step_layout))
        if len(tt):
            parts.append(self._part(self._trial_channel, trials, tt, cdr.TRIAL_LAYOUT))
        self._file.add_parts(parts)

    def flush(self) -> None:
        """Close the open chunk now (e.g. at a stage's end) so a crash cannot lose it."""
        self._file.flush_chunk()

    def close(self) -> None:
        """Finish the file: last chunk, summary, footer.  Idempotent."""
        self._finalizer()

    @property
    def path(self):
        return self._file.path

    @property
    def closed(self) -> bool:
        return self._file.closed

    def __enter__(self) -> McapLogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------

    def _part(self, channel: int, rows: np.ndarray, times: np.ndarray, layout) -> Part:
        """Rows as messages: their payloads written straight from the rows where the layout
        allows (cdr.gather), else CDR-encoded first; the bytes are the same."""
        gather = self._gather[layout.name]
        if gather is None or getattr(rows, "dtype", None) != layout.rows:
            return Part(channel, cdr.encode(rows, layout), times)  # its TypeError
        return Part(channel, rows, times, gather)

    def _times(self, log_time_ns, n: int) -> np.ndarray:
        """``n`` log times as uint64, checked: integers, never before the last one written,
        never decreasing."""
        times = np.asarray(log_time_ns)
        if times.shape != (n,):
            raise ValueError(f"need one log time per row: {n} rows, times of shape {times.shape}")
        if n == 0:
            return times.astype(np.uint64)
        if times.dtype != _UINT64:  # the runner's own blocks are uint64 already
            if times.dtype.kind not in "iu":
                raise TypeError(f"log times must be integer ns, not {times.dtype}")
            if times.dtype != np.int64:
                times = times.astype(np.int64)
            if self._last_time > _INT64_MAX:
                raise self._backwards(times)
        if message_records.goes_back(times, times.dtype.type(self._last_time)):
            raise self._backwards(times)
        return times.astype(np.uint64, copy=False)

    def _backwards(self, times: np.ndarray) -> ValueError:
        return ValueError(f"log time went backwards (last {self._last_time} ns, block starts "
                          f"at {int(times[0])} ns): sim time must not decrease through the file")


def _finish(container: McapContainer, owner_pid: int) -> None:
    if os.getpid() == owner_pid:
        container.finish()
    else:  # a forked child must not append a second summary to its parent's file
        container.abandon()


def open_sink(path: str | os.PathLike, level: str = "steps", **kwargs) -> StepSink:
    """The sink for a ``--log`` level: a NullSink for ``"off"``, else an McapLogWriter."""
    if level not in LOG_LEVELS:
        raise ValueError(f"log level must be one of {LOG_LEVELS}, not {level!r}")
    if level == "off":
        return NullSink()
    return McapLogWriter(path, level=level, **kwargs)
