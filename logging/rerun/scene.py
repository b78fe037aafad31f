"""The replay's 3D scene and signals, built from what a log carries, sent block-wise.

- the robots are the logged URDF, loaded twice through rerun's ``UrdfTree`` with one entity
  prefix and one frame prefix per robot (``/world/demonstrator/…``, frames
  ``demonstrator/base``, …), animated by the 8 logged joint angles through the log's own map
  of outputs to URDF joints (the ``body`` record: a wheel output drives both wheels of its
  side; neck and head stay at 0) and by the logged base poses;
- the objects are boxes of ``sim.object_size`` (config metadata) moved by their logged poses;
- the signals sit under ``/signals`` on the same two timelines (``step``, the global control
  step, and ``sim_time``, the log time): demonstrator vs imitator angle per output, output,
  teaching target and error per output, posture error, hidden activations by module (output
  pair), and each trial's final and average posture error.

All of it is written with ``send_columns`` — one call per entity per block of rows, never one
per step.  ``Scene`` is shared by the replay (export.py) and the live view (live.py), so a
replay and a live run look the same.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from grounding.core.body import OutputMap
from grounding.logging.reader import LogData
from grounding.logging.world import DEFAULT_OBJECT_SIZE, OBJECT_COLOR, ROLES, object_size

from .robots import Joint, Robot

APPLICATION_ID = "grounding"
STEP_TIMELINE = "step"
TIME_TIMELINE = "sim_time"

ROLE_COLOR = {"demonstrator": (230, 140, 40), "imitator": (60, 130, 230)}
COMMAND_COLORS = ((60, 130, 230), (60, 180, 90), (220, 60, 60))  # output, target, error
TRIAL_ERROR_COLORS = ((220, 60, 60), (150, 90, 200))  # final, average
HIDDEN_COLORS = ((40, 160, 160), (200, 120, 40))


def plot_names(outputs: OutputMap) -> tuple[str, ...]:
    """One plot per output, named after what it drives: its URDF joint, or (an output that
    drives several, a wheel side) the output's own name."""
    return tuple(joints[0] if len(joints) == 1 else name
                 for name, joints in zip(outputs.names, outputs.joints, strict=True))


def module_names(outputs: OutputMap) -> tuple[str, ...]:
    """Hidden units 2m, 2m+1 feed output pair m (the paper's four modules)."""
    return tuple(pair.replace(" ", "_") for pair in outputs.pairs)


# -- the scene and the signals ----------------------------------------------------------------

def _field(steps: np.ndarray, name: str) -> np.ndarray:
    """A field of a block of step rows as its own aligned, contiguous array.  A field of a
    packed record is a view at an odd offset; for a one-row block it even looks contiguous,
    and rerun would take its unaligned pointer as is (and abort the process)."""
    return np.require(steps[name], requirements=["C", "A", "O"])


def _repeat(text: str, n: int) -> pa.Array:
    """``[text] * n`` as an Arrow string array, built from buffers (a list would cost far more
    per million rows, and every row of a transform between named frames names its frames)."""
    b = text.encode("utf-8")
    offsets = np.arange(n + 1, dtype=np.int32) * len(b)
    return pa.Array.from_buffers(pa.utf8(), n, [None, pa.py_buffer(offsets), pa.py_buffer(b * n)])


class Scene:
    """The static scene (robots, objects, plot styles) and how a block of steps is sent.

    Built from the URDF text, the object size and the output map, so both the replay (which
    has a log) and the live view (which has what the runner passes to the log writer) can make
    one.  Without an output map (``outputs`` None) it is the fallback of a log that has none.
    """

    def __init__(self, urdf: str, object_size: Sequence[float] = DEFAULT_OBJECT_SIZE,
                 outputs: OutputMap | None = None):
        self.object_size = tuple(float(v) for v in object_size)
        self.outputs = outputs if outputs is not None else OutputMap.from_metadata({})
        self.plots = plot_names(self.outputs)
        self.modules = module_names(self.outputs)
        self.urdf_chunks: list = []
        self.root_frames: dict[str, str] = {}
        self.joints: dict[str, list[list[Joint]]] = {}  # role -> per output -> joints
        self.fixed_joints: dict[str, list[tuple[str, rr.Transform3D]]] = {}  # at angle 0
        self.notes: list[str] = [self.outputs.note] if self.outputs.note else []
        if urdf.strip():
            with tempfile.TemporaryDirectory(prefix="grounding-urdf-") as tmp:
                path = Path(tmp) / "robot.urdf"
                path.write_text(urdf, encoding="utf-8")
                for role in ROLES:
                    robot = Robot.load(path, role, self.outputs.joints)
                    self.urdf_chunks += robot.chunks
                    self.root_frames[role] = robot.root_frame
                    self.fixed_joints[role] = robot.fixed_joints
                    self.joints[role] = robot.joints
                    if robot.missing and role == ROLES[0]:
                        self.notes.append(f"the URDF lacks driven joints "
                                          f"{', '.join(robot.missing)}: not animated")
        else:
            self.notes.append("the log carries no URDF: robots not shown")

    @classmethod
    def from_log(cls, log: LogData) -> Scene:
        return cls.from_metadata(log.urdf, log.metadata)

    @classmethod
    def from_metadata(cls, urdf: str, metadata: Mapping[str, Mapping[str, str]]) -> Scene:
        return cls(urdf, object_size(metadata), OutputMap.from_metadata(metadata))

    # -- static ----------------------------------------------------------------------------

    def log_static(self, rec: rr.RecordingStream) -> None:
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if self.urdf_chunks:
            rr.send_chunks(self.urdf_chunks, recording=rec)
        for role in ROLES:
            base = f"/world/{role}"
            if role in self.root_frames:
                rec.log(
                    f"{base}/label",
                    rr.CoordinateFrame(self.root_frames[role]),
                    rr.Points3D(
                        [[0.0, 0.0, 1.75]], labels=[role], colors=[ROLE_COLOR[role]], radii=0.04
                    ),
                    static=True,
                )
            for name, transform in self.fixed_joints.get(role, []):
                rec.log(f"{base}/joints/{name}", transform, static=True)
            rec.log(
                f"/world/objects/{role}",
                rr.Boxes3D(
                    sizes=[self.object_size], colors=[OBJECT_COLOR[role]], fill_mode="solid"
                ),
                static=True,
            )
        for name in self.plots:
            rec.log(
                f"/signals/angle/{name}",
                rr.SeriesLines(
                    names=["demonstrator", "imitator"],
                    colors=[ROLE_COLOR["demonstrator"], ROLE_COLOR["imitator"]],
                ),
                static=True,
            )
            rec.log(
                f"/signals/command/{name}",
                rr.SeriesLines(names=["output", "target", "error"], colors=COMMAND_COLORS),
                static=True,
            )
        rec.log("/signals/posture_error", rr.SeriesLines(names=["posture error"]), static=True)
        rec.log(
            "/signals/trial_error",
            rr.SeriesPoints(names=["final", "average"], colors=TRIAL_ERROR_COLORS),
            static=True,
        )
        for m, name in enumerate(self.modules):
            rec.log(
                f"/signals/hidden/{name}",
                rr.SeriesLines(names=[f"h{2 * m}", f"h{2 * m + 1}"], colors=HIDDEN_COLORS),
                static=True,
            )

    # -- per step ----------------------------------------------------------------------------

    @staticmethod
    def indexes(steps: np.ndarray, log_time_ns: np.ndarray) -> list[rr.TimeColumn]:
        times = np.asarray(log_time_ns).astype(np.int64).view("timedelta64[ns]")
        return [
            rr.TimeColumn(STEP_TIMELINE, sequence=steps["step"].astype(np.int64)),
            rr.TimeColumn(TIME_TIMELINE, duration=times),
        ]

    def send_steps(
        self, rec: rr.RecordingStream, steps: np.ndarray, log_time_ns: np.ndarray
    ) -> None:
        """Every entity's columns for these STEP_DTYPE rows: one send_columns per entity."""
        if len(steps) == 0:
            return
        idx = self.indexes(steps, log_time_ns)
        n = len(steps)
        for role in ROLES:
            base = f"/world/{role}"
            angles = _field(steps, f"{role}_angles")
            if role in self.root_frames:
                pose = _field(steps, f"{role}_base_pose")
                rec.send_columns(
                    f"{base}/base_pose",
                    idx,
                    rr.Transform3D.columns(
                        translation=pose[:, :3],
                        quaternion=pose[:, 3:],
                        parent_frame=_repeat("tf#/world", n),
                        child_frame=_repeat(self.root_frames[role], n),
                    ),
                )
            for out, joints in enumerate(self.joints.get(role, [])):
                for j in joints:
                    rec.send_columns(
                        f"{base}/joints/{j.name}",
                        idx,
                        rr.Transform3D.columns(
                            translation=np.broadcast_to(np.float32(j.translation), (n, 3)),
                            quaternion=j.quaternions(angles[:, out]),
                            parent_frame=_repeat(j.parent_frame, n),
                            child_frame=_repeat(j.child_frame, n),
                        ),
                    )
            obj = _field(steps, f"{role}_object_pose")
            rec.send_columns(
                f"/world/objects/{role}",
                idx,
                rr.Transform3D.columns(translation=obj[:, :3], quaternion=obj[:, 3:]),
            )
        demo, imit = _field(steps, "demonstrator_angles"), _field(steps, "imitator_angles")
        out, target, error = (_field(steps, f) for f in ("output", "target", "error"))
        for i, name in enumerate(self.plots):
            rec.send_columns(
                f"/signals/angle/{name}",
                idx,
                rr.Scalars.columns(scalars=np.stack([demo[:, i], imit[:, i]], axis=1)),
            )
            rec.send_columns(
                f"/signals/command/{name}",
                idx,
                rr.Scalars.columns(
                    scalars=np.stack([out[:, i], target[:, i], error[:, i]], axis=1)
                ),
            )
        posture = _field(steps, "posture_error")
        rec.send_columns("/signals/posture_error", idx, rr.Scalars.columns(scalars=posture))
        hidden = _field(steps, "hidden")
        for m, name in enumerate(self.modules):
            rec.send_columns(
                f"/signals/hidden/{name}",
                idx,
                rr.Scalars.columns(scalars=hidden[:, 2 * m : 2 * m + 2]),
            )

    @staticmethod
    def send_trials(
        rec: rr.RecordingStream, trials: np.ndarray, last_steps: np.ndarray, times: np.ndarray
    ) -> None:
        """Each trial's final and average posture error, at the trial's last step."""
        if len(trials) == 0:
            return
        idx = [
            rr.TimeColumn(STEP_TIMELINE, sequence=np.asarray(last_steps, np.int64)),
            rr.TimeColumn(
                TIME_TIMELINE, duration=np.asarray(times).astype(np.int64).view("timedelta64[ns]")
            ),
        ]
        values = np.stack([trials["final_posture_error"], trials["average_posture_error"]], 1)
        rec.send_columns("/signals/trial_error", idx, rr.Scalars.columns(scalars=values))

    @staticmethod
    def send_events(
        rec: rr.RecordingStream,
        steps: np.ndarray,
        log_time_ns: np.ndarray,
        text: Sequence[str],
        level: Sequence[str],
    ) -> None:
        if len(text) == 0:
            return
        rec.send_columns(
            "/events",
            Scene.indexes(steps, log_time_ns),
            rr.TextLog.columns(text=list(text), level=list(level)),
        )


