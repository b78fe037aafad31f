"""The step-record schema: the one definition the recorder fills, the writer packs and every
reader decodes.

A step is a numpy structured row, never a Python dict (a dict costs more than the step's
physics in time and memory).  The recorder fills one block of rows per action and hands a
chunk's worth to a sink in one call; the MCAP writer turns them into CDR bytes.  Keeping the
field list here, once, is what lets the ros2msg text, the numpy dtype and the readers never
disagree.  The list is the model's: a step holds as many hidden activations as the network
has hidden units (``step_fields``), and every log says how many in its ``schema`` record, so a
reader decodes any log by what it says.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from grounding.core.names import PHASES, STAGES

SCHEMA_NAME = "grounding_msgs/msg/Step"
TRIAL_SCHEMA_NAME = "grounding_msgs/msg/Trial"
# Bumped whenever a field is added, removed or changes type; readers refuse other versions.
SCHEMA_VERSION = 1

N_JOINTS = 8  # driven joints = network outputs (core/body.py's output map)
N_HIDDEN = 8  # the paper's network's hidden units (section 2.2): the schema's default
POSE = 7  # x y z qx qy qz qw (pybullet's quaternion order)

# a stage's or a phase's code in the log is its index in core.names' tuples; the writer puts the
# names into every log's ``schema`` record, so a reader decodes them from the log
STAGE_CODE = {name: i for i, name in enumerate(STAGES)}
PHASE_CODE = {name: i for i, name in enumerate(PHASES)}


@dataclass(frozen=True)
class Field:
    name: str
    ros_type: str  # ros2msg primitive
    count: int  # 1 = scalar, N = fixed-size array
    comment: str

    @property
    def numpy_type(self) -> np.dtype:
        return np.dtype(_NUMPY[self.ros_type])


_NUMPY = {
    "uint8": "u1",
    "uint16": "u2",
    "uint32": "u4",
    "float32": "f4",
    "float64": "f8",
}

def step_fields(hidden_units: int = N_HIDDEN) -> tuple[Field, ...]:
    """A step's fields for a network of ``hidden_units`` hidden units."""
    return (
        Field("step", "uint32", 1, "global control step of the replication, from 0"),
        Field("stage", "uint8", 1, "0 BG, 1 HG1, 2 HG2, 3 TEST"),
        Field("epoch", "uint16", 1, "epoch within the stage, from 0 (TEST: 0)"),
        Field("trial", "uint16", 1, "trial within the epoch, from 0"),
        Field("trial_step", "uint16", 1, "step within the action, from 0"),
        Field("phase", "uint8", 1, "0 imitate, 1 recall, 2 transfer, 3 test"),
        Field("word", "uint8", 1,
              "input unit of the word heard (metadata 'words' maps it to a name)"),
        Field("cycle", "uint8", 1,
              "which defining word a recall/transfer cycle belongs to, else 0"),
        Field("demonstrator_angles", "float32", N_JOINTS,
              "rad; wheels counted from the action start"),
        Field("imitator_angles", "float32", N_JOINTS,
              "rad; same joint order as the network outputs"),
        Field("output", "float32", N_JOINTS, "network output = motor command in [-1, 1]"),
        Field("target", "float32", N_JOINTS, "teaching input used by backprop (NaN: none)"),
        Field("hidden", "float32", hidden_units,
              "hidden activations, modules are pairs 0-1 2-3 4-5 6-7" if hidden_units == N_HIDDEN
              else f"hidden activations of the network's {hidden_units} hidden units"),
        Field("error", "float32", N_JOINTS, "target - output (NaN where no target)"),
        Field("posture_error", "float32", 1,
              "RMS over the 8 joints of demonstrator - imitator, rad"),
        Field("learning_rate", "float32", 1, "0 when no weight changed at this step"),
        Field("demonstrator_base_pose", "float32", POSE, "world x y z qx qy qz qw"),
        Field("imitator_base_pose", "float32", POSE, "world x y z qx qy qz qw"),
        Field("demonstrator_object_pose", "float32", POSE, "world x y z qx qy qz qw"),
        Field("imitator_object_pose", "float32", POSE, "world x y z qx qy qz qw"),
    )


STEP_FIELDS = step_fields()

TRIAL_FIELDS: tuple[Field, ...] = (
    Field("stage", "uint8", 1, "0 BG, 1 HG1, 2 HG2, 3 TEST"),
    Field("epoch", "uint16", 1, "epoch within the stage"),
    Field("trial", "uint16", 1, "trial within the epoch"),
    Field("word", "uint8", 1, "input unit of the trial's word"),
    Field("phase", "uint8", 1, "phase of the scored action: 0 imitate, 2 transfer, 3 test"),
    Field("first_step", "uint32", 1, "global step of the trial's first step"),
    Field("n_steps", "uint32", 1, "steps the trial logged on /step"),
    Field("final_posture_error", "float32", 1, "RMS posture error at the action's last step, rad"),
    Field("average_posture_error", "float32", 1, "RMS posture error averaged over the action"),
)


def _dtype(fields: tuple[Field, ...]) -> np.dtype:
    return np.dtype(
        [(f.name, f.numpy_type, (f.count,)) if f.count > 1 else (f.name, f.numpy_type)
         for f in fields]
    )


@functools.cache
def step_dtype(hidden_units: int = N_HIDDEN) -> np.dtype:
    return _dtype(step_fields(hidden_units))


STEP_DTYPE = step_dtype()
TRIAL_DTYPE = _dtype(TRIAL_FIELDS)


def ros2msg_text(fields: tuple[Field, ...]) -> str:
    """The ros2msg schema text, field comments included, so a foreign tool shows what codes mean."""
    lines = []
    for f in fields:
        typ = f"{f.ros_type}[{f.count}]" if f.count > 1 else f.ros_type
        lines.append(f"{typ} {f.name}  # {f.comment}")
    return "\n".join(lines) + "\n"


def empty_steps(n: int, hidden_units: int = N_HIDDEN) -> np.ndarray:
    """A zeroed block of n step rows, ready to be filled."""
    return np.zeros(n, dtype=step_dtype(hidden_units))


def empty_trials(n: int) -> np.ndarray:
    return np.zeros(n, dtype=TRIAL_DTYPE)
