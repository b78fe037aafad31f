"""Replay of a logged episode in rerun: both robots in 3D and the signals that drove them.

``write_replay`` turns a selection of one replication's MCAP log (a stage, an epoch, a word)
into an ``.rrd`` file that opens ready to read: the blueprint saved in it puts the 3D scene
beside the plots.  Nothing is re-simulated; everything comes from the log:

- the robots are the logged URDF, loaded twice through rerun's ``UrdfTree`` with one entity
  prefix and one frame prefix per robot (``/world/demonstrator/…``, frames
  ``demonstrator/base``, …), animated by the 8 logged joint angles (the readout-to-URDF map is
  ``OUTPUT_JOINTS``: a wheel output drives both wheels of its side; neck and head stay at 0)
  and by the logged base poses;
- the objects are boxes of ``sim.object_size`` (config metadata) moved by their logged poses;
- the signals sit under ``/signals`` on the same two timelines (``step``, the global control
  step, and ``sim_time``, the log time): demonstrator vs imitator angle per joint, output,
  teaching target and error per joint, posture error, hidden activations by module, and each
  trial's final and average posture error; trial, phase and stage changes are text events
  under ``/events``.

All of it is written with ``send_columns`` — one call per entity per block of rows, never one
per step — which is what makes a whole replication (~750k steps) take seconds.  ``Scene`` is
shared with the live view (``rerun_live.LiveSink``), so a replay and a live run look the same.
"""

from __future__ import annotations

import json
import os
import tempfile
import uuid
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

import rerun as rr
import rerun.blueprint as rrb
import rerun.blueprint.encodings as rrbe
import rerun.urdf as rru
from grounding.logging import schema
from grounding.logging.errors import (
    LogFormatError,
    LogWriteError,
    ReplaySelectionError,
    ViewerError,
)
from grounding.logging.reader import LogData, read_log

APPLICATION_ID = "grounding"
ROLES = ("demonstrator", "imitator")
STEP_TIMELINE = "step"
TIME_TIMELINE = "sim_time"

# Network output i drives these URDF joints (DESIGN.md "Output pairs"); it is also the order of
# the 8 logged angles.  Kept here rather than imported from the sim: a log is read without it.
OUTPUT_JOINTS: tuple[tuple[str, ...], ...] = (
    ("shoulder_upper_arm_left",),
    ("upper_arm_forearm_left",),
    ("shoulder_upper_arm_right",),
    ("upper_arm_forearm_right",),
    ("torso_shoulder_left",),
    ("torso_shoulder_right",),
    ("wheel_front_left", "wheel_back_left"),
    ("wheel_front_right", "wheel_back_right"),
)
# One plot per output, named after what it drives.
OUTPUT_NAMES = tuple(g[0] for g in OUTPUT_JOINTS[:6]) + ("wheels_left", "wheels_right")
# Hidden units 2m, 2m+1 feed output pair m (the paper's four modules).
MODULE_NAMES = ("left_arm", "right_arm", "lift", "wheels")
DEFAULT_OBJECT_SIZE = (0.4, 0.24, 1.1)  # sim.object_size of the paper config, if not logged

ROLE_COLOR = {"demonstrator": (230, 140, 40), "imitator": (60, 130, 230)}
# Not blue: the URDF paints the arms blue (0.25 0.45 0.85), and a blue box held between them
# cannot be told from them.
OBJECT_COLOR = {"demonstrator": (220, 110, 70), "imitator": (70, 175, 110)}
COMMAND_COLORS = ((60, 130, 230), (60, 180, 90), (220, 60, 60))  # output, target, error
TRIAL_ERROR_COLORS = ((220, 60, 60), (150, 90, 200))  # final, average
HIDDEN_COLORS = ((40, 160, 160), (200, 120, 40))

SEND_ROWS = 1 << 16  # rows per send_columns call: chunks the viewer handles comfortably


# -- reading the configuration the log carries ------------------------------------------------


def object_size(metadata: Mapping[str, Mapping[str, str]]) -> tuple[float, float, float]:
    """``sim.object_size`` ([x depth, y width, z height], m) from the log's config metadata.

    The runner writes the config as TOML (record ``config``, key ``toml``); a flat key
    ``sim.object_size`` (a JSON list) in any record is read too.  The paper's size if neither.
    """
    import tomllib

    candidates: list = []
    for record in metadata.values():
        text = record.get("toml")
        if text:
            try:
                candidates.append(tomllib.loads(text).get("sim", {}).get("object_size"))
            except (tomllib.TOMLDecodeError, AttributeError):
                pass
        if "sim.object_size" in record:
            try:
                candidates.append(json.loads(record["sim.object_size"]))
            except ValueError:
                pass
    for value in candidates:
        try:
            size = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            continue
        if len(size) == 3 and all(v > 0 for v in size):
            return size  # type: ignore[return-value]
    return DEFAULT_OBJECT_SIZE


# -- choosing what to replay ------------------------------------------------------------------


@dataclass
class Selection:
    """Rows of ``log.steps`` to replay, in log order, and a one-line description of them."""

    index: np.ndarray
    label: str


def _ranges(values: Iterable[int]) -> str:
    """``[0, 1, 2, 5, 7, 8]`` → ``'0-2, 5, 7-8'``."""
    vals = sorted(set(int(v) for v in values))
    parts: list[str] = []
    start = prev = None
    for v in vals + [None]:
        if start is not None and (v is None or v != prev + 1):
            parts.append(f"{start}" if start == prev else f"{start}-{prev}")
            start = None
        if v is not None and start is None:
            start = v
        prev = v
    return ", ".join(parts) or "none"


def _stage_name(code: int) -> str:
    return schema.STAGES[code] if code < len(schema.STAGES) else f"stage {code}"


def _word_name(words: Sequence[str], code: int) -> str:
    return words[code] if code < len(words) and words[code] else f"word {code}"


def trial_words(log: LogData) -> np.ndarray:
    """Per step, the word of the trial it belongs to (a recall step's own input is the defining
    word, not the trial's).  From /trial; a trial without a row (a cut log) uses its steps'."""
    steps = log.steps
    out = steps["word"].copy()
    if len(log.trials) == 0 or len(steps) == 0:
        return out

    def key(a: np.ndarray) -> np.ndarray:
        return (
            (a["stage"].astype(np.uint64) << np.uint64(32))
            | (a["epoch"].astype(np.uint64) << np.uint64(16))
            | a["trial"].astype(np.uint64)
        )

    tkeys = key(log.trials)
    order = np.argsort(tkeys, kind="stable")
    tkeys = tkeys[order]
    skeys = key(steps)
    pos = np.clip(np.searchsorted(tkeys, skeys), 0, len(tkeys) - 1)
    found = tkeys[pos] == skeys
    out[found] = log.trials["word"][order][pos[found]]
    return out


def select_steps(
    log: LogData,
    *,
    stage: str | None = None,
    epoch: int | str | None = None,
    word: str | None = None,
    where: str | None = None,
) -> Selection:
    """The steps of ``stage`` (default ``TEST``; ``all`` for every stage), ``epoch`` (a number or
    ``last``: the last the stage has) and ``word`` (the trials of that word).  Raises
    ReplaySelectionError, one line listing what the log does have, for anything it has not."""
    where = where or str(log.path)
    steps = log.steps
    if len(steps) == 0:
        raise ReplaySelectionError(
            f"{where} has no steps to replay (a log written at level 'trials'?)"
        )
    codes = [int(c) for c in np.unique(steps["stage"])]
    present = [_stage_name(c) for c in codes]
    stage_text = "TEST" if stage is None else str(stage)
    if stage_text.lower() in ("all", "*"):
        mask = np.ones(len(steps), bool)
        label = "all stages"
    else:
        name = stage_text.upper()
        if name not in present:
            raise ReplaySelectionError(
                f"{where} has no stage {stage_text!r}; it has {', '.join(present)} (or 'all')"
            )
        mask = steps["stage"] == schema.STAGE_CODE[name]
        label = name
    chosen_stages = [c for c in codes if mask[steps["stage"] == c].any()]

    if epoch is not None:
        ep = steps["epoch"]
        if str(epoch).lower() == "last":
            keep = np.zeros(len(steps), bool)
            for c in chosen_stages:
                in_stage = mask & (steps["stage"] == c)
                keep |= in_stage & (ep == ep[in_stage].max())
            mask = keep
            label += " last epoch"
        else:
            listing = "; ".join(
                f"{_stage_name(c)} epochs {_ranges(ep[mask & (steps['stage'] == c)])}"
                for c in chosen_stages
            )
            try:
                e = int(epoch)
            except (TypeError, ValueError):
                raise ReplaySelectionError(
                    f"epoch must be a number or 'last', not {epoch!r}; {where}: {listing}"
                ) from None
            if not (mask & (ep == e)).any():
                raise ReplaySelectionError(f"{where} has no epoch {e} in {label}; it has {listing}")
            mask &= ep == e
            label += f" epoch {e}"

    if word is not None:
        tw = trial_words(log)
        here = sorted({int(w) for w in np.unique(tw[mask])})
        here_names = [_word_name(log.words, w) for w in here]
        name = str(word).upper()
        codes_for = [i for i, w in enumerate(log.words) if w.upper() == name]
        if not codes_for or not (mask & (tw == codes_for[0])).any():
            what = "no word" if not codes_for else "no trial of"
            raise ReplaySelectionError(
                f"{where} has {what} {word!r} in {label}; words there: {', '.join(here_names)}"
            )
        mask &= tw == codes_for[0]
        label += f" {log.words[codes_for[0]]}"
    return Selection(np.flatnonzero(mask), label)


# -- the scene and the signals ----------------------------------------------------------------


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of xyzw quaternions (broadcasting)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def _rpy_quat(rpy: Sequence[float]) -> np.ndarray:
    """URDF origin rpy (fixed-axis roll, pitch, yaw: R = Rz·Ry·Rx) as an xyzw quaternion."""
    r, p, y = (float(v) / 2 for v in rpy)
    qx = np.array([np.sin(r), 0, 0, np.cos(r)])
    qy = np.array([0, np.sin(p), 0, np.cos(p)])
    qz = np.array([0, 0, np.sin(y), np.cos(y)])
    return _quat_mul(qz, _quat_mul(qy, qx))


def _field(steps: np.ndarray, name: str) -> np.ndarray:
    """A field of a block of step rows as its own aligned, contiguous array.  A field of a
    packed record is a view at an odd offset; for a one-row block it even looks contiguous,
    and rerun would take its unaligned pointer as is (and abort the process)."""
    return np.require(steps[name], requirements=["C", "A", "O"])


def _repeat(text: str, n: int) -> pa.Array:
    """``[text] * n`` as an Arrow string array, built from buffers (a list would take ~40 ms
    per million rows, and every row of a transform between named frames names its frames)."""
    b = text.encode("utf-8")
    offsets = np.arange(n + 1, dtype=np.int32) * len(b)
    return pa.Array.from_buffers(pa.utf8(), n, [None, pa.py_buffer(offsets), pa.py_buffer(b * n)])


@dataclass(frozen=True)
class _Joint:
    """One animated URDF joint: what ``UrdfJoint.compute_transform`` needs, kept as data."""

    name: str
    parent_frame: str
    child_frame: str
    translation: tuple[float, float, float]
    origin_quat: np.ndarray  # xyzw
    axis: np.ndarray  # unit vector

    def quaternions(self, angles: np.ndarray) -> np.ndarray:
        """(N, 4) xyzw rotation of the child frame for joint angles ``angles`` (rad), unclamped:
        the replay shows exactly the logged angle."""
        half = np.asarray(angles, np.float64) / 2
        q = np.empty((len(half), 4))
        q[:, :3] = np.sin(half)[:, None] * self.axis
        q[:, 3] = np.cos(half)
        if not np.allclose(self.origin_quat, (0, 0, 0, 1)):
            q = _quat_mul(self.origin_quat, q)
        return q.astype(np.float32)


class Scene:
    """The static scene (robots, objects, plot styles) and how a block of steps is sent.

    Built from the URDF text and the object size, so both the replay (which has a log) and the
    live view (which has what the runner passes to the log writer) can make one.
    """

    def __init__(self, urdf: str, object_size: Sequence[float] = DEFAULT_OBJECT_SIZE):
        self.object_size = tuple(float(v) for v in object_size)
        self.urdf_chunks: list = []
        self.root_frames: dict[str, str] = {}
        self.joints: dict[str, list[list[_Joint]]] = {}  # role -> per output -> joints
        self.fixed_joints: dict[str, list[tuple[str, rr.Transform3D]]] = {}  # at angle 0
        self.notes: list[str] = []
        if urdf.strip():
            with tempfile.TemporaryDirectory(prefix="grounding-urdf-") as tmp:
                path = Path(tmp) / "robot.urdf"
                path.write_text(urdf, encoding="utf-8")
                for role in ROLES:
                    self._load_robot(path, role)
        else:
            self.notes.append("the log carries no URDF: robots not shown")

    def _load_robot(self, path: Path, role: str) -> None:
        try:
            tree = rru.UrdfTree.from_file_path(
                path,
                None,
                frame_prefix=f"{role}/",
                static_transform_entity_path=f"/world/{role}/tf_static",
            )
        except Exception as exc:  # the bindings raise plain ValueError/RuntimeError
            raise LogFormatError(f"the log's URDF cannot be loaded by rerun: {exc}") from exc
        root = f"/{tree.name}"
        prefix = f"/world/{role}"
        # The joints' own static transforms are logged by ``log_static``, on one entity per
        # joint: rerun lets only one entity define a frame, and the driven ones are animated.
        for chunk in tree.stream(include_joint_transforms=False):
            path_ = chunk.entity_path
            if "/collision_geometries" in path_:
                continue  # the same boxes as the visuals: drawing both would only flicker
            if path_ == root or path_.startswith(root + "/"):
                chunk = chunk.with_entity_path(prefix + path_[len(root) :])
            self.urdf_chunks.append(chunk)
        self.root_frames[role] = f"{role}/{tree.root_link().name}"
        driven = {n for g in OUTPUT_JOINTS for n in g}
        self.fixed_joints[role] = [
            (j.name, j.compute_transform(0.0, clamp=False))
            for j in tree.joints()
            if j.name not in driven or j.joint_type not in ("revolute", "continuous")
        ]
        per_output: list[list[_Joint]] = []
        for group in OUTPUT_JOINTS:
            found = []
            for name in group:
                j = tree.get_joint_by_name(name)
                if j is None or j.joint_type not in ("revolute", "continuous"):
                    continue
                axis = np.asarray(j.axis, np.float64)
                axis = axis / (np.linalg.norm(axis) or 1.0)
                found.append(
                    _Joint(
                        name=name,
                        parent_frame=f"{role}/{j.parent_link}",
                        child_frame=f"{role}/{j.child_link}",
                        translation=tuple(float(v) for v in j.origin_xyz),
                        origin_quat=_rpy_quat(j.origin_rpy),
                        axis=axis,
                    )
                )
            per_output.append(found)
        missing = [n for g, f in zip(OUTPUT_JOINTS, per_output, strict=True) for n in g
                   if n not in {j.name for j in f}]
        if missing and role == ROLES[0]:
            self.notes.append(f"the URDF lacks driven joints {', '.join(missing)}: not animated")
        self.joints[role] = per_output

    @classmethod
    def from_log(cls, log: LogData) -> Scene:
        return cls(log.urdf, object_size(log.metadata))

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
        for name in OUTPUT_NAMES:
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
        for m, name in enumerate(MODULE_NAMES):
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
        for i, name in enumerate(OUTPUT_NAMES):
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
        for m, name in enumerate(MODULE_NAMES):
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


def describe_changes(
    steps: np.ndarray,
    words: Sequence[str],
    trial_word: np.ndarray | None = None,
    previous: np.ndarray | None = None,
    detail: str = "trial",
) -> tuple[np.ndarray, list[str], list[str]]:
    """Rows of ``steps`` where a stage, a trial or a phase/cycle begins, with their text events
    (levels STAGE, TRIAL, PHASE); ``detail="epoch"`` (the live view) gives one EPOCH event per
    epoch instead of the trials and phases.  ``previous`` is the row before ``steps[0]`` (the
    live view's last row), so a block that continues a trial starts no new one.
    Returns (row positions, texts, levels)."""
    n = len(steps)
    if n == 0:
        return np.zeros(0, np.int64), [], []
    tw = steps["word"] if trial_word is None else trial_word
    before = steps[0] if previous is None else previous

    def changed(f: str) -> np.ndarray:  # row differs from the row before it in field f
        a = steps[f]
        out = np.empty(n, bool)
        out[0] = a[0] != before[f]
        np.not_equal(a[1:], a[:-1], out=out[1:])
        return out

    new_stage = changed("stage")
    new_epoch = new_stage | changed("epoch")
    new_trial = new_epoch | changed("trial")
    new_phase = new_trial | changed("phase") | changed("cycle")
    if previous is None:
        new_trial[0] = new_stage[0] = new_epoch[0] = new_phase[0] = True
    if detail == "epoch":
        at = np.flatnonzero(new_epoch)
        st, ep = steps["stage"][at].tolist(), steps["epoch"][at].tolist()
        rows, texts, levels = [], [], []
        for k, r in enumerate(at.tolist()):
            if new_stage[r]:
                rows.append(r)
                texts.append(f"stage {_stage_name(st[k])} begins")
                levels.append("STAGE")
            rows.append(r)
            texts.append(f"{_stage_name(st[k])} epoch {ep[k]}")
            levels.append("EPOCH")
        return np.asarray(rows, np.int64), texts, levels
    at = np.flatnonzero(new_phase)
    cols = {f: steps[f][at].tolist() for f in ("stage", "epoch", "trial", "phase", "cycle", "word")}
    trial_of = tw[at].tolist()
    rows: list[int] = []
    texts: list[str] = []
    levels: list[str] = []
    for k, r in enumerate(at.tolist()):
        stage = _stage_name(cols["stage"][k])
        code = cols["phase"][k]
        phase = schema.PHASES[code] if code < len(schema.PHASES) else f"phase {code}"
        if new_stage[r]:
            rows.append(r)
            texts.append(f"stage {stage} begins")
            levels.append("STAGE")
        if new_trial[r]:
            # a recall happens only inside a grounding transfer, whose word it does not show
            kind = "transfer" if phase in ("recall", "transfer") else phase
            known = trial_word is not None or phase != "recall"
            word = _word_name(words, trial_of[k]) if known else "a new word"
            rows.append(r)
            texts.append(
                f"{stage} epoch {cols['epoch'][k]} trial {cols['trial'][k]}: {word} ({kind})"
            )
            levels.append("TRIAL")
        if phase in ("recall", "transfer"):  # the cycles of a grounding transfer
            rows.append(r)
            texts.append(
                f"{phase} cycle {cols['cycle'][k]}: input {_word_name(words, cols['word'][k])}"
            )
            levels.append("PHASE")
    return np.asarray(rows, np.int64), texts, levels


def blueprint(
    *, timeline: str = TIME_TIMELINE, live: bool = False, active_tab: int = 0
) -> rrb.Blueprint:
    """3D scene on the left; plots (tabs: angles, commands, hidden) and events on the right."""

    def grid(kind: str, name: str) -> rrb.Grid:
        views = [
            rrb.TimeSeriesView(
                origin=f"/signals/{kind}/{n}",
                name=n.replace("_", " "),
                plot_legend=rrb.PlotLegend(visible=(i == 0)),
            )
            for i, n in enumerate(OUTPUT_NAMES)
        ]
        return rrb.Grid(*views, grid_columns=2, name=name)

    hidden = rrb.Grid(
        *[
            rrb.TimeSeriesView(origin=f"/signals/hidden/{n}", name=f"hidden: {n.replace('_', ' ')}")
            for n in MODULE_NAMES
        ],
        grid_columns=2,
        name="hidden units by module",
    )
    errors = rrb.TimeSeriesView(
        name="posture error (rad)",
        origin="/signals",
        contents=["/signals/posture_error", "/signals/trial_error"],
    )
    scene = rrb.Spatial3DView(
        origin="/world",
        name="demonstrator (+y) and imitator (-y)",
        # in front of both robots (they face +x), the demonstrator on the right
        eye_controls=rrb.EyeControls3D(
            position=(8.5, -1.6, 4.2), look_target=(0.3, 0.0, 0.45), eye_up=(0, 0, 1)
        ),
        defaults=[
            rr.Boxes3D.from_fields(fill_mode="solid"),
            rr.Cylinders3D.from_fields(fill_mode="solid"),
        ],
    )
    right = rrb.Vertical(
        rrb.Tabs(
            grid("angle", "joint angles: demonstrator vs imitator"),
            grid("command", "output, target, error"),
            hidden,
            active_tab=active_tab,
        ),
        errors,
        rrb.TextLogView(
            origin="/events",
            name="events",
            columns=rrb.TextLogColumns(
                timeline_columns=[
                    rrbe.TimelineColumn(STEP_TIMELINE),
                    rrbe.TimelineColumn(TIME_TIMELINE, visible=False),
                ],
                text_log_columns=[
                    rrbe.TextLogColumn("LogLevel"),
                    rrbe.TextLogColumn("Body"),
                    rrbe.TextLogColumn("EntityPath", visible=False),
                ],
            ),
        ),
        row_shares=[3, 1.2, 1],
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, right, column_shares=[1.1, 1]),
        rrb.TimePanel(
            timeline=timeline,
            play_state="following" if live else "playing",
            state="collapsed",
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


# -- the viewer -------------------------------------------------------------------------------


def find_viewer() -> str:
    """Path of the ``rerun`` viewer executable, or ViewerError (one line) where none can run:
    not installed, or (on Linux) no display to open a window on."""
    import shutil
    import sys

    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ViewerError(
            "no display to open the rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset)"
        )
    beside = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise ViewerError("the rerun viewer is not installed (no 'rerun' executable found)")
    return found


def open_in_viewer(path: str | os.PathLike) -> None:
    """Open an .rrd in a new, detached rerun viewer (ViewerError where none can run)."""
    import subprocess

    viewer = find_viewer()
    try:
        subprocess.Popen(
            [viewer, str(path)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as exc:
        raise ViewerError(f"could not start the rerun viewer {viewer}: {exc}") from None


# -- the replay file --------------------------------------------------------------------------


def _manifest_logs(folder: Path) -> list[Path]:
    manifest = folder / "manifest.json"
    if manifest.is_file():
        try:
            logs = json.loads(manifest.read_text(encoding="utf-8"))["logs"]
        except (ValueError, KeyError, TypeError) as exc:
            raise LogFormatError(f"{manifest}: not a run manifest ({exc})") from None
        return [folder / str(p) for p in logs]
    return sorted(folder.glob("*.mcap"))


def load_replication(run_or_log: str | os.PathLike | LogData, replication: int = 0
                     ) -> tuple[LogData, str]:
    """The log of ``replication`` of a run folder (or the log file / LogData itself), and a
    name for it in messages."""
    if isinstance(run_or_log, LogData):
        if replication not in (0, None):
            raise ReplaySelectionError(
                f"{run_or_log.path} is a single log: replication 0 only, not {replication}"
            )
        return run_or_log, str(run_or_log.path)
    path = Path(run_or_log)
    if path.is_dir():
        logs = _manifest_logs(path)
        have = [i for i, p in enumerate(logs) if p.is_file()]
        if not have:
            raise ReplaySelectionError(f"{path}: no replication logs (no manifest.json, no .mcap)")
        try:
            r = int(replication)
        except (TypeError, ValueError):
            r = -1
        if r not in have:
            raise ReplaySelectionError(
                f"{path} has no replication {replication!r}; it has {_ranges(have)}"
            )
        return read_log(logs[r]), f"replication {r} of {path}"
    if path.is_file():
        if replication not in (0, None):
            raise ReplaySelectionError(
                f"{path} is a single log: replication 0 only, not {replication}"
            )
        return read_log(path), str(path)
    raise ReplaySelectionError(f"{path}: no such run folder or log file")


def write_replay(
    run_or_log: str | os.PathLike | LogData,
    out_path: str | os.PathLike,
    *,
    replication: int = 0,
    stage: str | None = None,
    epoch: int | str | None = None,
    word: str | None = None,
    every: int = 1,
) -> Path:
    """Write the ``.rrd`` replay of a selection of one replication (default: its TEST stage).

    ``run_or_log`` is a run folder (its ``manifest.json`` lists the logs), one MCAP log, or a
    LogData already read.  ``stage`` is BG, HG1, HG2, TEST or ``all``; ``epoch`` a number or
    ``last``; ``word`` a word of the lexicon (its trials).  ``every`` keeps one step in
    ``every`` (a whole replication is ~1.5 KB a step in the file).  Raises
    ReplaySelectionError (one line listing what exists) for a selection the run does not have,
    LogWriteError if the file cannot be written.  Returns the path written.
    """
    if not isinstance(every, int) or every < 1:
        raise ReplaySelectionError(f"every must be a whole number >= 1, not {every!r}")
    log, where = load_replication(run_or_log, replication)
    sel = select_steps(log, stage=stage, epoch=epoch, word=word, where=where)
    out = Path(out_path)
    if out.is_dir():
        raise LogWriteError(f"{out} is a folder, not a file name")
    if out.exists() and out.suffix != ".rrd":
        raise LogWriteError(f"refusing to overwrite {out}: not an .rrd file")
    if not out.parent.is_dir():
        raise LogWriteError(f"{out}: folder {out.parent} does not exist")
    try:
        with open(out, "wb"):
            pass
    except OSError as exc:
        raise LogWriteError(f"{out}: cannot write ({exc.strerror or exc})") from None
    scene = Scene.from_log(log)
    index = sel.index[::every]
    label = sel.label if every == 1 else f"{sel.label}, every {every} steps"

    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    try:
        rec.save(out, default_blueprint=blueprint())
        rec.send_recording_name(f"{where}: {label}")
        scene.log_static(rec)
        steps, times = log.steps, log.step_log_time_ns
        for a in range(0, len(index), SEND_ROWS):
            rows = index[a : a + SEND_ROWS]
            scene.send_steps(rec, steps[rows], times[rows])
        _send_replay_events(rec, log, sel.index, index, label, scene)
        rec.flush()
    finally:
        rec.disconnect()
    return out


def _send_replay_events(
    rec: rr.RecordingStream,
    log: LogData,
    selected: np.ndarray,
    shown: np.ndarray,
    label: str,
    scene: Scene,
) -> None:
    """Text events (notes, stage/trial/phase changes) and the per-trial errors."""
    steps, times = log.steps[shown], log.step_log_time_ns[shown]
    rows, texts, levels = describe_changes(steps, log.words, trial_words(log)[shown])
    notes = [f"replay of {label}: {len(shown)} steps"] + scene.notes + log.notes
    first = np.zeros(len(notes), np.int64)
    Scene.send_events(
        rec,
        np.concatenate([steps[first], steps[rows]]),
        np.concatenate([times[first], times[rows]]),
        notes + texts,
        ["INFO"] * len(notes) + levels,
    )
    if len(log.trials):  # the trials that end inside the selection
        last = log.trials["first_step"].astype(np.int64) + log.trials["n_steps"] - 1
        inside = np.isin(last, log.steps["step"][selected].astype(np.int64))
        if inside.any():
            Scene.send_trials(
                rec, log.trials[inside], last[inside], log.trial_log_time_ns[inside]
            )
