"""Running one robot through a motor program and measuring what it did.

`grounding demo` uses this to show that the demonstrator's programs do what their words say;
the tests use it to hold them to it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pybullet as p

from .body import OUTPUT_NAMES
from .world import World


@dataclass
class ActionSummary:
    final_angles: dict[str, float]  # the 8 driven angles at the last step, rad
    angle_change: dict[str, float]  # last step minus the posture before the action, rad
    max_base_tilt_deg: float
    base_forward_m: float  # base displacement along the robot's forward axis
    object_forward_m: float  # the robot's object, along the same axis
    forearms_touch_object: dict[str, bool]

    def to_json(self) -> dict:
        return asdict(self)


def forward_axis(orientation: tuple[float, ...]) -> np.ndarray:
    """The robot's forward (+x body axis) in the world, flattened onto the floor."""
    m = p.getMatrixFromQuaternion(orientation)
    f = np.array([m[0], m[3], 0.0])
    return f / np.linalg.norm(f)


def perform(world: World, role: int, program: np.ndarray) -> ActionSummary:
    """Reset the world, drive robot ``role`` with ``program`` (steps x 8), the other idle."""
    world.reset()
    rid, oid = world.robots[role], world.objects[role]
    start = world.angles(role)
    world.angles(1 - role)
    base0, obj0 = world.pose(rid), world.pose(oid)
    fwd = forward_axis(tuple(base0[3:]))
    idle = np.zeros(program.shape[1])
    tilt = 0.0
    for command in program:
        world.command(role, command)
        world.command(1 - role, idle)
        world.step()
        world.angles(role)
        world.angles(1 - role)
        tilt = max(tilt, world.base_tilt(role))
    final = world.angles(role)
    base1, obj1 = world.pose(rid), world.pose(oid)
    return ActionSummary(
        final_angles=dict(zip(OUTPUT_NAMES, final.round(6).tolist(), strict=True)),
        angle_change=dict(zip(OUTPUT_NAMES, (final - start).round(6).tolist(), strict=True)),
        max_base_tilt_deg=round(math.degrees(tilt), 4),
        base_forward_m=round(float((base1[:3] - base0[:3]) @ fwd), 6),
        object_forward_m=round(float((obj1[:3] - obj0[:3]) @ fwd), 6),
        forearms_touch_object={side: world.contact(role, f"forearm_{side}")
                               for side in ("left", "right")},
    )
