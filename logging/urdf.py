"""The URDF a log carries, read without the simulator: its joints as data, and its link names
under a prefix.

A view of a log poses the robot itself from the logged angles, as ROS's robot_state_publisher
does: each joint's child frame sits at the joint origin (xyz, rpy) in the parent frame, turned
about the joint axis by the joint's angle.  The rerun replay and the ROS 2 export both pose
links this way, with the helpers here.  Parsed with ``xml.etree``: ``logging/`` must not import
the simulator that generated the file (tests/test_layout.py).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grounding.logging.errors import LogFormatError

MOVING = ("revolute", "continuous", "prismatic")  # the joint types a joint state moves


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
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


def rpy_quat(rpy: Sequence[float]) -> np.ndarray:
    """URDF origin rpy (fixed-axis roll, pitch, yaw: R = Rz·Ry·Rx) as an xyzw quaternion."""
    r, p, y = (float(v) / 2 for v in rpy)
    qx = np.array([np.sin(r), 0, 0, np.cos(r)])
    qy = np.array([0, np.sin(p), 0, np.cos(p)])
    qz = np.array([0, 0, np.sin(y), np.cos(y)])
    return quat_mul(qz, quat_mul(qy, qx))


@dataclass(frozen=True)
class Joint:
    """One URDF joint between two frames, kept as the data that poses its child."""

    name: str
    parent_frame: str
    child_frame: str
    translation: tuple[float, float, float]
    origin_quat: np.ndarray  # xyzw
    axis: np.ndarray  # unit vector
    kind: str = "revolute"

    def quaternions(self, angles: np.ndarray) -> np.ndarray:
        """(N, 4) xyzw rotation of the child frame for joint angles ``angles`` (rad), unclamped:
        a view shows exactly the logged angle."""
        return self._turned(angles).astype(np.float32)

    def _turned(self, angles: np.ndarray) -> np.ndarray:
        half = np.asarray(angles, np.float64) / 2
        q = np.empty((len(half), 4))
        q[:, :3] = np.sin(half)[:, None] * self.axis
        q[:, 3] = np.cos(half)
        if not np.allclose(self.origin_quat, (0, 0, 0, 1)):
            q = quat_mul(self.origin_quat, q)
        return q

    def poses(self, values: np.ndarray) -> np.ndarray:
        """(N, 7) float64 child-in-parent poses (x y z qx qy qz qw) for joint positions
        ``values`` (rad, or m for a prismatic joint; ignored by a fixed one)."""
        values = np.asarray(values, np.float64)
        out = np.empty((len(values), 7))
        out[:, :3] = self.translation
        out[:, 3:] = self.origin_quat
        if self.kind == "prismatic":  # slides along the axis, turned by the origin
            turned = _rotate(self.origin_quat, self.axis)
            out[:, :3] += values[:, None] * turned
        elif self.kind in MOVING:
            out[:, 3:] = self._turned(values)
        return out


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vector ``v`` turned by unit xyzw quaternion ``q``."""
    u, w = q[:3], q[3]
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def _floats(text: str | None, default: Sequence[float], what: str) -> tuple[float, ...]:
    if text is None:
        return tuple(default)
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != len(default):
        raise LogFormatError(f"the log's URDF has a bad {what} {text!r}")
    return values


def _parse(urdf: str) -> ET.Element:
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise LogFormatError(f"the log's URDF is not XML ({exc})") from None
    if root.tag != "robot":
        raise LogFormatError(f"the log's URDF has root <{root.tag}>, not <robot>")
    return root


def read_joints(urdf: str, prefix: str = "") -> list[Joint]:
    """Every joint of ``urdf``, in file order, its frames the link names under ``prefix``.
    An axis defaults to x and an origin to zero, as the URDF spec says."""
    joints = []
    for j in _parse(urdf).iter("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None or not j.get("name"):
            raise LogFormatError(f"the log's URDF has a joint without a name, parent or child: "
                                 f"{ET.tostring(j, encoding='unicode')[:80]!r}")
        origin, axis_el = j.find("origin"), j.find("axis")
        xyz = _floats(None if origin is None else origin.get("xyz"), (0, 0, 0), "origin xyz")
        rpy = _floats(None if origin is None else origin.get("rpy"), (0, 0, 0), "origin rpy")
        axis = np.asarray(_floats(None if axis_el is None else axis_el.get("xyz"), (1, 0, 0),
                                  "axis"), np.float64)
        joints.append(Joint(
            name=j.get("name"),
            parent_frame=prefix + parent.get("link", ""),
            child_frame=prefix + child.get("link", ""),
            translation=xyz,  # type: ignore[arg-type]
            origin_quat=rpy_quat(rpy),
            axis=axis / (np.linalg.norm(axis) or 1.0),
            kind=j.get("type", "fixed"),
        ))
    return joints


def root_link(urdf: str) -> str:
    """The one link that is no joint's child: where the robot's base pose attaches."""
    root = _parse(urdf)
    children = {c.get("link") for c in root.iter("child")}
    roots = [link.get("name") for link in root.iter("link") if link.get("name") not in children]
    if len(roots) != 1:
        raise LogFormatError(f"the log's URDF has {len(roots)} root links, not one")
    return roots[0]


def prefixed(urdf: str, prefix: str, name: str | None = None) -> str:
    """``urdf`` with every link (and every joint's parent and child) named ``prefix + link``,
    and the robot called ``name``: one description per robot whose links are the frame names
    that robot's transforms use.  Joint names stay as they are."""
    root = _parse(urdf)
    if name is not None:
        root.set("name", name)
    for link in root.iter("link"):
        link.set("name", prefix + link.get("name", ""))
    for j in root.iter("joint"):
        for end in ("parent", "child"):
            el = j.find(end)
            if el is not None:
                el.set("link", prefix + el.get("link", ""))
    return ET.tostring(root, encoding="unicode", xml_declaration=True)
