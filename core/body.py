"""What the 8 network outputs drive (section 2.2's output pairs), and how a log carries it.

The simulator drives its joints by this map; the writer side puts it into every log as the
``body`` metadata record; a reader of a log (the replay, the analysis) takes it from there,
never from here, so a log is read as it was written whatever this file says later.  Only a
log written before the record existed falls back to the map below, and says so.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass

from .errors import GroundingError

# Names of the 8 driven quantities, in network-output order (the order of every logged angle).
OUTPUT_NAMES: tuple[str, ...] = (
    "left_shoulder_upper_arm",
    "left_upper_arm_forearm",
    "right_shoulder_upper_arm",
    "right_upper_arm_forearm",
    "left_torso_shoulder",
    "right_torso_shoulder",
    "left_wheels",
    "right_wheels",
)

# Which URDF joints each output drives (wheels: both of a side get the same command; the
# readout is their mean angle since the action began).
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

# Outputs 2m and 2m+1 form pair m; in the modular network, hidden units 2m and 2m+1 feed
# only that pair (section 2.2: "four groups of two hidden nodes to four pairs of output nodes").
OUTPUT_PAIRS: tuple[str, ...] = ("left arm", "right arm", "lifts", "wheels")

BODY_RECORD = "body"  # the name of the metadata record


class BodyRecordError(GroundingError):
    """A log whose ``body`` record is damaged."""


@dataclass(frozen=True)
class OutputMap:
    """The output map of one log."""

    names: tuple[str, ...]
    joints: tuple[tuple[str, ...], ...]
    pairs: tuple[str, ...]
    logged: bool = True  # False: the log had no ``body`` record and this is the fallback

    @property
    def note(self) -> str:
        """What a reader should say about where the map came from ("" when from the log)."""
        if self.logged:
            return ""
        return (f"the log has no {BODY_RECORD!r} metadata record (written before logs carried "
                "their output map): read with the paper body's map of outputs to joints")

    @classmethod
    def from_metadata(cls, metadata: Mapping[str, Mapping[str, str]]) -> OutputMap:
        record = metadata.get(BODY_RECORD)
        if record is None:
            return cls(OUTPUT_NAMES, OUTPUT_JOINTS, OUTPUT_PAIRS, logged=False)
        try:
            names = tuple(json.loads(record["output_names"]))
            joints = tuple(tuple(g) for g in json.loads(record["output_joints"]))
            pairs = tuple(json.loads(record["output_pairs"]))
        except (KeyError, TypeError, ValueError) as e:
            raise BodyRecordError(f"the log's {BODY_RECORD!r} metadata record cannot be read "
                                  f"({type(e).__name__}: {e})") from None
        if len(names) != len(joints):
            raise BodyRecordError(f"the log's {BODY_RECORD!r} record names {len(names)} "
                                  f"outputs but maps {len(joints)}")
        return cls(names, joints, pairs)


def body_record() -> dict[str, str]:
    """The ``body`` metadata record every log carries (JSON lists, as MCAP metadata is text)."""
    return {
        "output_names": json.dumps(list(OUTPUT_NAMES)),
        "output_joints": json.dumps([list(g) for g in OUTPUT_JOINTS]),
        "output_pairs": json.dumps(list(OUTPUT_PAIRS)),
    }
