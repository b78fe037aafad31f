"""The robot body of Cangelosi & Riga (2006), section 2.1, as one typed spec.

Every size and joint range below is the paper's (in its "ODE length points", read as metres).
What the paper does not give (masses, where segments attach, axis directions) is chosen here so
that the body behaves: light arms on a heavy base, so an arm stretched forward never tips it.
The URDF is generated from this spec and nothing else, so changing a number here changes the
robot everywhere, including the copy that travels inside every log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from grounding.core.body import OUTPUT_JOINTS as OUTPUT_JOINTS
from grounding.core.body import OUTPUT_NAMES as OUTPUT_NAMES

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Box:
    """Sizes as the paper gives them: width (y), length (x), height (z)."""

    width: float
    length: float
    height: float


@dataclass(frozen=True)
class BodySpec:
    # --- the paper's geometry (section 2.1) ---
    wheel_width: float = 0.2
    wheel_radius: float = 0.25
    base: Box = Box(0.75, 0.75, 0.25)
    torso: Box = Box(0.25, 0.25, 0.75)
    neck: Box = Box(0.25, 0.25, 0.25)
    head: Box = Box(0.35, 0.5, 0.25)
    shoulder: Box = Box(0.25, 0.25, 0.25)
    # Upper arm and forearm: 0.25 x 0.25 x 0.75; their long side (the paper's "height") lies
    # along the arm.
    upper_arm: Box = Box(0.25, 0.25, 0.75)
    forearm: Box = Box(0.25, 0.25, 0.75)

    # --- the paper's joint ranges (section 2.1), in radians ---
    torso_shoulder_range: tuple[float, float] = (-90 * DEG, 90 * DEG)  # 180 deg, vertical plane
    shoulder_upper_arm_range: tuple[float, float] = (0.0, 90 * DEG)  # 90 deg, horizontal plane
    upper_arm_forearm_range: tuple[float, float] = (0.0, 90 * DEG)  # 90 deg
    torso_neck_range: tuple[float, float] = (-45 * DEG, 45 * DEG)  # 90 deg, vertical plane
    neck_head_range: tuple[float, float] = (-90 * DEG, 90 * DEG)  # 180 deg, horizontal plane

    # --- not in the paper: masses (kg), chosen so the base stays flat under any arm posture ---
    base_mass: float = 12.0
    wheel_mass: float = 0.5
    torso_mass: float = 2.0
    neck_mass: float = 0.2
    head_mass: float = 0.4
    shoulder_mass: float = 0.2
    upper_arm_mass: float = 0.3
    forearm_mass: float = 0.3

    # Default posture (section 2.3.1): 45 deg at shoulder-upper-arm and upper-arm-forearm; at
    # 45/45 the upper arm points diagonally outward and the forearm straight ahead, so the two
    # forearms stand parallel either side of the object.
    default_shoulder_upper_arm: float = 45 * DEG
    default_upper_arm_forearm: float = 45 * DEG

    @property
    def base_height_above_ground(self) -> float:
        """Base centre height: the wheel axles sit at the base's mid-height."""
        return self.wheel_radius


@dataclass(frozen=True)
class JointInfo:
    """One of the 12 degrees of freedom, named as the URDF names it."""

    name: str
    kind: str  # "wheel", "lift", "shoulder", "elbow", "neck", "head"
    side: str  # "left", "right" or ""


# The 12 DOF in URDF order.  Driven joints map onto the 8 network outputs in pairs
# (core/body.py, the output map): left arm, right arm, the two lifts, the two wheel sides.
JOINTS: tuple[JointInfo, ...] = (
    JointInfo("wheel_front_left", "wheel", "left"),
    JointInfo("wheel_back_left", "wheel", "left"),
    JointInfo("wheel_front_right", "wheel", "right"),
    JointInfo("wheel_back_right", "wheel", "right"),
    JointInfo("torso_shoulder_left", "lift", "left"),
    JointInfo("shoulder_upper_arm_left", "shoulder", "left"),
    JointInfo("upper_arm_forearm_left", "elbow", "left"),
    JointInfo("torso_shoulder_right", "lift", "right"),
    JointInfo("shoulder_upper_arm_right", "shoulder", "right"),
    JointInfo("upper_arm_forearm_right", "elbow", "right"),
    JointInfo("torso_neck", "neck", ""),
    JointInfo("neck_head", "head", ""),
)

# The 8 network outputs' names (OUTPUT_NAMES) and the URDF joints each drives (OUTPUT_JOINTS)
# are grounding.core.body's: every log carries them, so a log is read without the simulator.
OUTPUT_KINDS: tuple[str, ...] = ("shoulder", "elbow", "shoulder", "elbow", "lift", "lift",
                                 "wheel", "wheel")


def default_posture(spec: BodySpec) -> dict[str, float]:
    """Joint angles before every action, by URDF joint name; joints not named rest at 0."""
    a, b = spec.default_shoulder_upper_arm, spec.default_upper_arm_forearm
    return {
        "shoulder_upper_arm_left": a,
        "upper_arm_forearm_left": b,
        "shoulder_upper_arm_right": a,
        "upper_arm_forearm_right": b,
    }


PAPER_BODY = BodySpec()


def per_kind(config, suffix: str) -> dict[str, float]:
    """A per-kind SimConfig value (``arm_`` serves both arm joints) keyed by OUTPUT_KINDS."""
    arm = getattr(config, f"arm_{suffix}")
    return {"shoulder": arm, "elbow": arm, "lift": getattr(config, f"lift_{suffix}"),
            "wheel": getattr(config, f"wheel_{suffix}")}
