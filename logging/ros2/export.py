"""An episode of a run as a ROS 2 MCAP file, which rerun and Foxglove animate as it is.

The training log is lean on purpose (one fixed-layout /step message a step: docs/ARCHITECTURE.md,
"The log's chunk layout"): it has
the 8 driven angles and the base and object poses, but no /tf and no joint states, which are
what a ROS tool poses a URDF with.  ``write_ros2`` derives them, for a selection of one
replication (the same choice as the replay: logging/select.py), as robot_state_publisher
would, and writes them beside the selected /step and /trial messages, copied through:

- ``/<robot>/robot_description`` (std_msgs/String): the log's URDF, links under ``<robot>/``;
- ``/<robot>/object/robot_description``: the robot's box, as a one-link URDF;
- ``/<robot>/joint_states`` (sensor_msgs/JointState): every moving joint, by URDF name;
- ``/tf`` (tf2_msgs/TFMessage): per step, the moving links, the bases and the boxes in
  ``world``; ``/tf_static``: the fixed joints, once;
- ``/step`` and ``/trial``: the log's own messages (same schemas, same bytes), and the log's
  metadata records, so the export still reads as a log of those steps.

Log time is sim time from the episode's first step (the training log's time of that step is
the ``ros2_export`` record's ``time_origin_ns``), and every header stamp is its message's log
time; channels carry rosbag2's ``offered_qos_profiles`` (qos.py).  The file is written through
grounding.core.files (a temporary name beside it, linked into place, never over an existing
file or through a symbolic link), with MCAP's chunk, data-section and summary CRCs.
"""

from __future__ import annotations

import contextlib
import os
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import BinaryIO, Unpack

import numpy as np
from mcap.writer import CompressionType, Writer

from grounding.core import files, runfolder
from grounding.core.body import OutputMap
from grounding.logging import cdr, schema
from grounding.logging.errors import LogExistsError, LogFormatError, LogWriteError
from grounding.logging.reader import LogData
from grounding.logging.select import Choice, choose, trials_ending_in
from grounding.logging.world import OBJECT_COLOR, ROLES, object_size

from . import qos, wire
from .bodies import WORLD_FRAME, RobotState, object_description, object_frame
from .view import view_path, write_view

STEP_TOPIC, TRIAL_TOPIC = "/step", "/trial"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"
BLOCK = 4096  # steps packed per numpy pass
EXPORT_RECORD = "ros2_export"  # the metadata record that says what this file is


def write_ros2(
    run_or_log: str | os.PathLike | LogData,
    out_path: str | os.PathLike | None = None,
    *,
    rerun_view: bool = True,
    **choice: Unpack[Choice],
) -> Path:
    """Write the ROS 2 export of a selection of one replication (default: its TEST stage).

    The selection is the replay's (``grounding.logging.rerun.export.write_replay``): a run
    folder, a log or a LogData; ``stage`` BG, HG1, HG2, TEST or ``all``; ``epoch`` a number or
    ``last``; ``word`` a word's trials; ``every`` one step in ``every``.  ``out_path`` defaults
    to ``ros2-<selection>.mcap`` beside the log (core.runfolder.ros2_name).  Raises
    ReplaySelectionError for a selection the run does not have, LogFormatError for a file that
    is not a log (or a log without a URDF), LogExistsError if ``out_path`` exists and
    LogWriteError if it cannot be written.  With ``rerun_view`` the same file as rerun opens
    it ready to read is written beside it (``<name>.rrd``: view.py).  Returns the MCAP's path.
    """
    episode = choose(run_or_log, **choice)
    log = episode.log
    out = _checked_out(Path(out_path) if out_path is not None
                       else episode.default_out(runfolder.ros2_name))
    if not log.urdf.strip():
        raise LogFormatError(f"{episode.where} carries no URDF (/robot_description): "
                             "no robot to pose")
    outputs = OutputMap.from_metadata(log.metadata)
    robots = [RobotState.from_log(log.urdf, role, outputs) for role in ROLES]
    index = episode.shown
    notes = [outputs.note] if outputs.note else []
    if robots[0].missing:
        notes.append(f"the URDF lacks driven joints {', '.join(robots[0].missing)}: not posed")
    record = {"source": str(log.path), "selection": episode.label, "steps": str(len(index)),
              "time_origin_ns": str(episode_start(log, index)), "notes": "; ".join(notes)}
    view = _checked_out(view_path(out)) if rerun_view else None
    selected = trials_ending_in(log, episode.selected)
    with _as_log_errors():
        files.write_with(out, lambda f: _write(f, log, index, selected, robots, record))
    if view is not None:  # rerun's own import of the file, with its layout, beside it
        write_view(out, view)
    return out


@contextlib.contextmanager
def _as_log_errors():
    """grounding.core.files' errors as the log's own (LogExistsError, LogWriteError)."""
    try:
        yield
    except files.FileExistsWriteError as e:
        raise LogExistsError(str(e)) from None
    except files.WriteError as e:
        raise LogWriteError(str(e)) from None


def episode_start(log: LogData, index: np.ndarray) -> int:
    """The training log's time of the episode's first step: the export's time 0."""
    return int(log.step_log_time_ns[index[0]]) if len(index) else 0


def _checked_out(out: Path) -> Path:
    """The export's name, checked before any work: free (no file, no link), in a folder."""
    with _as_log_errors():
        return files.check_new_file(out)


def _library() -> str:
    try:
        return f"grounding-transfer {version('grounding-transfer')}"
    except PackageNotFoundError:
        return "grounding-transfer"


class _Channels:
    """The export's schemas and channels in one mcap Writer."""

    def __init__(self, writer: Writer):
        self.writer = writer
        self._schemas: dict[str, int] = {}
        self.ids: dict[str, int] = {}

    def add(self, topic: str, name: str, definition: str, latched: bool = False) -> int:
        if name not in self._schemas:
            self._schemas[name] = self.writer.register_schema(name, "ros2msg",
                                                              definition.encode())
        self.ids[topic] = self.writer.register_channel(topic, "cdr", self._schemas[name],
                                                       metadata=qos.channel_metadata(latched))
        return self.ids[topic]

    def put(self, topic: str, time: int, data: bytes, sequence: int = 0) -> None:
        self.writer.add_message(self.ids[topic], log_time=time, data=data, publish_time=time,
                                sequence=sequence)


def _write(f: BinaryIO, log: LogData, index: np.ndarray, trials: np.ndarray,
           robots: list[RobotState], record: dict[str, str]) -> None:
    writer = Writer(f, compression=CompressionType.ZSTD, enable_crcs=True, enable_data_crcs=True)
    writer.start(profile="ros2", library=_library())
    ch = _Channels(writer)
    ch.add(STEP_TOPIC, schema.SCHEMA_NAME, schema.ros2msg_text(schema.STEP_FIELDS))
    ch.add(TRIAL_TOPIC, schema.TRIAL_SCHEMA_NAME, schema.ros2msg_text(schema.TRIAL_FIELDS))
    ch.add(TF_TOPIC, wire.TF_NAME, wire.TF_DEFINITION)
    ch.add(TF_STATIC_TOPIC, wire.TF_NAME, wire.TF_DEFINITION, latched=True)
    for r in robots:
        ch.add(f"/{r.role}/robot_description", wire.STRING_NAME, wire.STRING_DEFINITION,
               latched=True)
        ch.add(f"/{r.role}/object/robot_description", wire.STRING_NAME, wire.STRING_DEFINITION,
               latched=True)
        ch.add(f"/{r.role}/joint_states", wire.JOINT_STATE_NAME, wire.JOINT_STATE_DEFINITION)
    for name in sorted(log.metadata):
        writer.add_metadata(name, dict(log.metadata[name]))
    writer.add_metadata(EXPORT_RECORD, record)

    # time from the episode's first step: the training log's sim time of it is the record's
    start = episode_start(log, index)
    times = log.step_log_time_ns[index].astype(np.int64) - start
    _write_latched(ch, robots, log.metadata, 0)
    tf = wire.tf_message(
        [(WORLD_FRAME, r.root_frame) for r in robots]
        + [f for r in robots for f in r.moving_frames()]
        + [(WORLD_FRAME, object_frame(r.role)) for r in robots]
    )
    joint_states = {r.role: wire.joint_state(r.joint_names) for r in robots}
    # each trial goes after the last kept step at or before its own log time
    trial_times = log.trial_log_time_ns[trials].astype(np.int64) - start
    after = np.searchsorted(times, trial_times, side="right")
    trial_payloads = cdr.encode(log.trials[trials], cdr.TRIAL_LAYOUT)
    t = 0
    for a in range(0, len(index), BLOCK):
        rows = index[a : a + BLOCK]
        steps, n = log.steps[rows], len(rows)
        stamp = wire.stamps(times[a : a + n])
        payloads = {STEP_TOPIC: cdr.encode(steps, cdr.STEP_LAYOUT)}
        poses = [steps[f"{r.role}_base_pose"] for r in robots]
        for r in robots:
            positions = r.positions(steps[f"{r.role}_angles"])
            poses += r.moving_poses(positions)
            payloads[f"/{r.role}/joint_states"] = joint_states[r.role].pack(
                n, {**stamp, "position": positions})
        poses += [steps[f"{r.role}_object_pose"] for r in robots]
        payloads[TF_TOPIC] = tf.pack(n, {**stamp, **{f"pose{k}": p for k, p in enumerate(poses)}})
        numbers = steps["step"].tolist()
        for i, time in enumerate(times[a : a + n].tolist()):
            for topic, block in payloads.items():
                ch.put(topic, time, block[i].tobytes(), numbers[i])
            while t < len(trials) and after[t] <= a + i + 1:
                ch.put(TRIAL_TOPIC, int(trial_times[t]), trial_payloads[t].tobytes())
                t += 1
    writer.finish()


def _write_latched(ch: _Channels, robots: list[RobotState], metadata, time: int) -> None:
    """What ROS latches (transient local): the descriptions and /tf_static, at the start."""
    size = object_size(metadata)
    for r in robots:
        ch.put(f"/{r.role}/robot_description", time, cdr.encode_string(r.description))
        ch.put(f"/{r.role}/object/robot_description", time, cdr.encode_string(
            object_description(r.role, size, OBJECT_COLOR[r.role])))
    frames = [f for r in robots for f in r.static_frames()]
    poses = [p for r in robots for p in r.static_poses()]
    static = wire.tf_message(frames).pack(1, {**wire.stamps(np.array([time])),
                                              **{f"pose{k}": p for k, p in enumerate(poses)}})
    ch.put(TF_STATIC_TOPIC, time, static[0].tobytes())
