"""One robot running a motor program alone, recorded step by step, and what it did.

The learner replays a recording as the demonstrator's performance of a word; `grounding demo`
summarises one to show that the demonstrator's programs do what their words say, and the
tests hold them to it.  "Alone" means the other robot sleeps: though the two never touch, a
moving neighbour reorders the solver's contacts and shifts a robot's trajectory by up to
0.03 rad, so a performance is only the same every time when it has the solver to itself.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pybullet as p

from .body import OUTPUT_NAMES
from .programs import program_for
from .stepio.base import Demonstration, Live, Replay
from .world import World

MOVED_RAD = 0.05  # a joint "moved" in an action if its angle changed by more than this


@dataclass(frozen=True)
class Recording:
    """What the world gave, step by step, for one program."""

    start: list[float]  # the 8 driven angles before the first step
    angles: list[list[float]]  # after each step
    base: list[tuple[float, ...]]  # the robot's base pose (x y z qx qy qz qw) after each step
    object: list[tuple[float, ...]]  # its object's pose after each step
    base_start: tuple[float, ...]
    object_start: tuple[float, ...]
    forearms_touch_object: dict[str, bool]  # at the last step


def record(world: World, role: int, program: np.ndarray) -> Recording:
    """Reset the world and drive robot ``role`` with ``program`` (steps x 8), the other
    asleep."""
    world.reset()
    world.pause(1 - role)
    rid, oid = world.robots[role], world.objects[role]
    start = world.angles_list(role)
    base0, obj0 = world.pose_tuple(rid), world.pose_tuple(oid)
    angles, base, obj = [], [], []
    for command in program.tolist():
        world.command(role, command)
        world.step()
        angles.append(world.angles_list(role))
        base.append(world.pose_tuple(rid))
        obj.append(world.pose_tuple(oid))
    touching = {side: world.contact(role, f"forearm_{side}") for side in ("left", "right")}
    return Recording(start, angles, base, obj, base0, obj0, touching)


class Demonstrator:
    """The demonstrator's performances in one world, word by word: its program (the motor's:
    sim/programs.py) and, under ``sim.demonstrator_replay``, its recording, made alone the
    first time the word is needed and replayed from then on."""

    def __init__(self, world: World, steps: int):
        self.world = world
        self.steps = steps
        self.replay = world.config.demonstrator_replay
        self._programs: dict[str, np.ndarray] = {}
        self._recordings: dict[str, Recording] = {}
        self._demonstrations: dict[str, Demonstration] = {}

    def program(self, word: str, segments: list[list[str]]) -> np.ndarray:
        """The program of ``word``: per segment, the (steps, 8) program of its basic words
        done at once, one segment after another (a sequence word's action: its first word's
        program, then its second's, each as it is performed alone)."""
        if word not in self._programs:
            self._programs[word] = np.concatenate(
                [program_for(self.world, basic_words, self.steps) for basic_words in segments])
        return self._programs[word]

    def recording(self, word: str, segments: list[list[str]]) -> Recording | None:
        """The recorded performance of ``word``, or None when it performs live."""
        if not self.replay:
            return None
        if word not in self._recordings:
            self._recordings[word] = record(self.world, 0, self.program(word, segments))
        return self._recordings[word]

    def demonstration(self, word: str, segments: list[list[str]]) -> Demonstration:
        """What the demonstrator does while the imitator acts (sim/stepio/base.py)."""
        if word not in self._demonstrations:
            rec = self.recording(word, segments)
            if rec is None:
                self._demonstrations[word] = Live(self.program(word, segments))
            else:
                self._demonstrations[word] = Replay(np.array([rec.start, *rec.angles]),
                                                    np.array(rec.base), np.array(rec.object))
        return self._demonstrations[word]


@dataclass
class ActionSummary:
    final_angles: dict[str, float]  # the 8 driven angles at the last step, rad
    angle_change: dict[str, float]  # last step minus the posture before the action, rad
    max_base_tilt_deg: float
    base_forward_m: float  # base displacement along the robot's forward axis
    object_forward_m: float  # the robot's object, along the same axis
    forearms_touch_object: dict[str, bool]

    @property
    def moved(self) -> dict[str, float]:
        """The joints that moved (by more than MOVED_RAD), and by how much."""
        return {k: v for k, v in self.angle_change.items() if abs(v) > MOVED_RAD}

    def to_json(self) -> dict:
        return asdict(self)


def forward_axis(orientation: tuple[float, ...]) -> np.ndarray:
    """The robot's forward (+x body axis) in the world, flattened onto the floor."""
    m = p.getMatrixFromQuaternion(orientation)
    f = np.array([m[0], m[3], 0.0])
    return f / np.linalg.norm(f)


def perform(world: World, role: int, program: np.ndarray) -> ActionSummary:
    """Record robot ``role`` running ``program`` alone and summarise what it did."""
    return summarise(record(world, role, program))


def summarise(rec: Recording) -> ActionSummary:
    """What a robot did in a recorded action: where its joints, base and object ended up."""
    start, final = np.array(rec.start), np.array(rec.angles[-1])
    base0, base1 = np.array(rec.base_start), np.array(rec.base[-1])
    obj0, obj1 = np.array(rec.object_start), np.array(rec.object[-1])
    fwd = forward_axis(tuple(base0[3:]))
    max_tilt = max(tilt(pose[3:]) for pose in rec.base)
    return ActionSummary(
        final_angles=dict(zip(OUTPUT_NAMES, final.round(6).tolist(), strict=True)),
        angle_change=dict(zip(OUTPUT_NAMES, (final - start).round(6).tolist(), strict=True)),
        max_base_tilt_deg=round(math.degrees(max_tilt), 4),
        base_forward_m=round(float((base1[:3] - base0[:3]) @ fwd), 6),
        object_forward_m=round(float((obj1[:3] - obj0[:3]) @ fwd), 6),
        forearms_touch_object=rec.forearms_touch_object,
    )


def tilt(orientation) -> float:
    """Angle between a body's up axis (quaternion x y z w) and the world's, in radians."""
    up_z = p.getMatrixFromQuaternion(tuple(orientation))[8]
    return math.acos(max(-1.0, min(1.0, up_z)))
