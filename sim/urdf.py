"""URDF generated from the body spec.

Generated, not hand-written, so the paper's numbers live in one place (`body.py`) and the file
inside each log is exactly the robot that was simulated.  Link frames sit at the proximal joint
of each segment, so a joint angle in the log is the angle a viewer must apply to replay it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .body import PAPER_BODY, BodySpec

WHEEL_COLLISIONS = ("cylinder", "sphere")


@dataclass(frozen=True)
class UrdfOptions:
    # "cylinder" is the paper's wheel; "sphere" is a cheaper contact of the same radius that
    # bench/bench_sim.py measures against it (the wheels roll on the same radius either way).
    wheel_collision: str = "cylinder"
    # Joint effort limits (N m) written into the URDF; the motor's own limits are in SimConfig.
    effort: float = 100.0


def _box_inertia(m: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def _link(name: str, mass: float, size: tuple[float, float, float], xyz: tuple[float, ...],
          color: str) -> str:
    """A box link whose box is offset by xyz from the link frame (the joint)."""
    ixx, iyy, izz = _box_inertia(mass, *size)
    origin = f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" rpy="0 0 0"/>'
    geom = f'<geometry><box size="{size[0]:.6g} {size[1]:.6g} {size[2]:.6g}"/></geometry>'
    return f"""  <link name="{name}">
    <inertial>{origin}<mass value="{mass:.6g}"/>
      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>
    <visual>{origin}{geom}<material name="{color}"/></visual>
    <collision>{origin}{geom}</collision>
  </link>
"""


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, ...],
           axis: tuple[float, float, float] | None = None,
           limits: tuple[float, float] | None = None, effort: float = 100.0,
           velocity: float = 20.0) -> str:
    s = f"""  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" rpy="0 0 0"/>
"""
    if axis is not None:
        s += f'    <axis xyz="{axis[0]:g} {axis[1]:g} {axis[2]:g}"/>\n'
    if limits is not None:
        s += (f'    <limit lower="{limits[0]:.9g}" upper="{limits[1]:.9g}" effort="{effort:g}" '
              f'velocity="{velocity:g}"/>\n')
    elif kind == "continuous":
        s += f'    <limit effort="{effort:g}" velocity="{velocity:g}"/>\n'
    return s + "  </joint>\n"


def _wheel(name: str, spec: BodySpec, wheel_collision: str) -> str:
    m, r, w = spec.wheel_mass, spec.wheel_radius, spec.wheel_width
    ixx = izz = m * (3 * r * r + w * w) / 12
    iyy = m * r * r / 2
    rot = f'<origin xyz="0 0 0" rpy="{math.pi / 2:.9g} 0 0"/>'
    visual = f'<geometry><cylinder radius="{r:g}" length="{w:g}"/></geometry>'
    if wheel_collision == "sphere":
        collision = ('<origin xyz="0 0 0" rpy="0 0 0"/>'
                     f'<geometry><sphere radius="{r:g}"/></geometry>')
    else:
        collision = rot + visual
    return f"""  <link name="{name}">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{m:g}"/>
      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>
    <visual>{rot}{visual}<material name="wheel"/></visual>
    <collision>{collision}</collision>
  </link>
"""


def robot_urdf(spec: BodySpec = PAPER_BODY, options: UrdfOptions = UrdfOptions(),
               name: str = "grounding_robot") -> str:
    """The robot as URDF text.  Forward is +x, left is +y, up is +z."""
    if options.wheel_collision not in WHEEL_COLLISIONS:
        raise ValueError(f"wheel_collision must be one of {WHEEL_COLLISIONS}, "
                         f"not {options.wheel_collision!r}")
    b, t, n, h, s = spec.base, spec.torso, spec.neck, spec.head, spec.shoulder
    ua, fa = spec.upper_arm, spec.forearm
    e = options.effort
    parts = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>\n',
             '  <material name="body"><color rgba="0.75 0.75 0.78 1"/></material>\n',
             '  <material name="arm"><color rgba="0.25 0.45 0.85 1"/></material>\n',
             '  <material name="head"><color rgba="0.95 0.75 0.3 1"/></material>\n',
             '  <material name="wheel"><color rgba="0.15 0.15 0.15 1"/></material>\n']
    # Base: its frame is its centre, at wheel-axle height.
    parts.append(_link("base", spec.base_mass, (b.length, b.width, b.height), (0, 0, 0), "body"))
    wx = b.length / 2 - spec.wheel_radius
    wy = b.width / 2 + spec.wheel_width / 2
    for wname, x, y in (("front_left", wx, wy), ("back_left", -wx, wy),
                        ("front_right", wx, -wy), ("back_right", -wx, -wy)):
        parts.append(_wheel(f"wheel_{wname}_link", spec, options.wheel_collision))
        parts.append(_joint(f"wheel_{wname}", "continuous", "base", f"wheel_{wname}_link",
                            (x, y, 0), axis=(0, 1, 0), effort=e))
    # Torso on the base (fixed).
    parts.append(_link("torso", spec.torso_mass, (t.length, t.width, t.height),
                       (0, 0, t.height / 2), "body"))
    parts.append(_joint("base_torso", "fixed", "base", "torso", (0, 0, b.height / 2)))
    # Neck (nods: vertical plane) and head (turns: horizontal plane).
    parts.append(_link("neck", spec.neck_mass, (n.length, n.width, n.height),
                       (0, 0, n.height / 2), "body"))
    parts.append(_joint("torso_neck", "revolute", "torso", "neck", (0, 0, t.height),
                        axis=(0, 1, 0), limits=spec.torso_neck_range, effort=e))
    parts.append(_link("head", spec.head_mass, (h.length, h.width, h.height),
                       (0, 0, h.height / 2), "head"))
    parts.append(_joint("neck_head", "revolute", "neck", "head", (0, 0, n.height),
                        axis=(0, 0, 1), limits=spec.neck_head_range, effort=e))
    # Arms.  Axes are mirrored between sides so that the same angle means the same posture on
    # both arms: lift > 0 raises the arm, shoulder > 0 swings the upper arm outward, elbow > 0
    # bends the forearm inward (towards the object).
    for side, sy in (("left", 1.0), ("right", -1.0)):
        shoulder_y = sy * (t.width / 2 + s.width / 2)
        parts.append(_link(f"shoulder_{side}", spec.shoulder_mass, (s.length, s.width, s.height),
                           (0, 0, 0), "body"))
        parts.append(_joint(f"torso_shoulder_{side}", "revolute", "torso", f"shoulder_{side}",
                            (0, shoulder_y, t.height - s.height / 2), axis=(0, -1, 0),
                            limits=spec.torso_shoulder_range, effort=e))
        parts.append(_link(f"upper_arm_{side}", spec.upper_arm_mass,
                           (ua.height, ua.width, ua.length),
                           (s.length / 2 + ua.height / 2, 0, 0), "arm"))
        parts.append(_joint(f"shoulder_upper_arm_{side}", "revolute", f"shoulder_{side}",
                            f"upper_arm_{side}", (0, 0, 0), axis=(0, 0, sy),
                            limits=spec.shoulder_upper_arm_range, effort=e))
        parts.append(_link(f"forearm_{side}", spec.forearm_mass,
                           (fa.height, fa.width, fa.length), (fa.height / 2, 0, 0), "arm"))
        parts.append(_joint(f"upper_arm_forearm_{side}", "revolute", f"upper_arm_{side}",
                            f"forearm_{side}", (s.length / 2 + ua.height, 0, 0), axis=(0, 0, -sy),
                            limits=spec.upper_arm_forearm_range, effort=e))
    parts.append("</robot>\n")
    return "".join(parts)
