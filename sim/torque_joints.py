"""The joints under the paper's force motor (``sim.motor = "torque"``, section 2.2): free of
pybullet's default motors, and the two wheels of a side chained."""

from __future__ import annotations

import pybullet as p


def free(client: int, rid: int, driven: list[int], damping: list[float],
         friction: list[float]) -> None:
    """The engine's default velocity motors give way to dry friction of the configured
    strength (a zero-speed motor that can push no harder), plus damping."""
    for j, d in zip(driven, damping, strict=True):
        p.changeDynamics(rid, j, jointDamping=d, physicsClientId=client)
    p.setJointMotorControlArray(rid, driven, p.VELOCITY_CONTROL,
                                targetVelocities=[0.0] * len(driven),
                                forces=friction, physicsClientId=client)


def chain_wheels(client: int, rid: int, names: dict[str, int], axle: bool = False) -> None:
    """A gear between the front and back wheel of each side (``sim.wheel_chain``), and with
    ``axle`` one between the two front wheels too (``sim.wheel_axle``): all four turn as one."""
    pairs = [("wheel_front_left", "wheel_back_left"), ("wheel_front_right", "wheel_back_right")]
    for front, back in pairs + ([("wheel_front_left", "wheel_front_right")] if axle else []):
        chain = p.createConstraint(rid, names[front], rid, names[back], p.JOINT_GEAR,
                                   (0, 1, 0), (0, 0, 0), (0, 0, 0), physicsClientId=client)
        # pybullet's gear ratio -1 turns the two the same way
        p.changeConstraint(chain, gearRatio=-1, maxForce=1000, physicsClientId=client)
