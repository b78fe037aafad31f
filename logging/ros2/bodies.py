"""What the export publishes for each body: a robot's description, joint states and
transforms as ROS's robot_state_publisher would publish them, and each object's box.

Frames are namespaced by robot: the links of the demonstrator are ``demonstrator/base``,
``demonstrator/upper_arm_left`` and so on, under one ``world`` frame.  Each robot's description
is the log's URDF with its links renamed so (and the robot named after its role), so that a
viewer which draws a URDF's links in the frames of the same names (rerun's MCAP importer,
Foxglove's 3D panel) finds each robot's transforms without a prefix setting of its own.

Joint states name every joint that moves (all 12 DOF of the paper's body), by its URDF name.
The log holds the angles of the 8 driven outputs; the log's own output map (the ``body``
record) says which joints each drives: both wheels of a side take the side's angle, which
counts from the start of the action (as logged), and the undriven neck and head stay at 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grounding.core.body import OutputMap
from grounding.logging.urdf import MOVING, Joint, prefixed, read_joints, root_link

WORLD_FRAME = "world"


@dataclass(frozen=True)
class RobotState:
    """One robot of the export: its description and how a logged step poses it."""

    role: str
    description: str  # the URDF, links under ``<role>/``
    root_frame: str  # ``<role>/<root link>``: the base pose's child
    moving: tuple[Joint, ...]  # the joint state's joints, in URDF order
    fixed: tuple[Joint, ...]  # published once, on /tf_static
    sources: np.ndarray  # per moving joint, the output whose angle it takes (-1: held at 0)
    missing: tuple[str, ...]  # driven joints the URDF lacks

    @classmethod
    def from_log(cls, urdf: str, role: str, outputs: OutputMap) -> RobotState:
        prefix = f"{role}/"
        joints = read_joints(urdf, prefix)
        moving = tuple(j for j in joints if j.kind in MOVING)
        source = {name: out for out, group in enumerate(outputs.joints) for name in group}
        names = {j.name for j in moving}
        return cls(
            role=role,
            description=prefixed(urdf, prefix, name=role),
            root_frame=prefix + root_link(urdf),
            moving=moving,
            fixed=tuple(j for j in joints if j.kind not in MOVING),
            sources=np.array([source.get(j.name, -1) for j in moving], np.int64),
            missing=tuple(n for group in outputs.joints for n in group if n not in names),
        )

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.moving)

    def positions(self, angles: np.ndarray) -> np.ndarray:
        """(N, joints) float64 joint positions from (N, 8) logged output angles."""
        out = np.zeros((len(angles), len(self.moving)))
        driven = self.sources >= 0
        out[:, driven] = np.asarray(angles, np.float64)[:, self.sources[driven]]
        return out

    def moving_frames(self) -> list[tuple[str, str]]:
        return [(j.parent_frame, j.child_frame) for j in self.moving]

    def moving_poses(self, positions: np.ndarray) -> list[np.ndarray]:
        """Per moving joint, its child's (N, 7) pose in its parent for these positions."""
        return [j.poses(positions[:, k]) for k, j in enumerate(self.moving)]

    def static_frames(self) -> list[tuple[str, str]]:
        return [(j.parent_frame, j.child_frame) for j in self.fixed]

    def static_poses(self) -> list[np.ndarray]:
        return [j.poses(np.zeros(1)) for j in self.fixed]


def object_frame(role: str) -> str:
    return f"{role}/object"


def object_description(role: str, size: Sequence[float], rgb: Sequence[int]) -> str:
    """A one-link URDF of the box given to ``role``'s robot, its link the box's frame: the
    standard way to give a viewer a shape to draw in a frame that /tf moves."""
    x, y, z = (f"{float(v):.6g}" for v in size)
    r, g, b = (f"{c / 255:.3g}" for c in rgb)
    return (
        f'<?xml version="1.0"?>\n<robot name="{role}_object">\n'
        f'  <link name="{object_frame(role)}"><visual><geometry><box size="{x} {y} {z}"/>'
        f'</geometry><material name="object"><color rgba="{r} {g} {b} 1"/></material>'
        f"</visual></link>\n</robot>\n"
    )
